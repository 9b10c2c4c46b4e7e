# The documentation site: `bash scripts/docs.sh` builds it offline into site/ (mkdocs build
# --strict: a broken link, a missing page or a missing API reference fails); .ci/run runs it.
site_name: gripperopt
site_description: Simulation-based design optimisation of underactuated tendon-driven grippers (MuJoCo + NSGA-II)
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: false   # the built site opens from file:// as well as from a server

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.highlight

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null        # the docstrings are prose (no Args:/Returns: sections)
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3

hooks:
  - scripts/mkdocs_api.py   # the API page's list of names, read from gripperopt/__init__.py

# the paper-scale study's report as `gripperopt study` wrote it: its figures are not committed
# (docs/results/paper-scale/README.md), so it is kept as a file, not built as a page
exclude_docs: |
  results/paper-scale/report.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

nav:
  - Getting started: index.md
  - User guide:
      - Evaluate a design and its pictures: guide/evaluate.md
      - Optimise and run a study: guide/optimize.md
      - The report, the explorer and pick: guide/report.md
      - Fabricate: fabrication.md
      - Your own tasks: tasks.md
      - A Dask cluster on several machines: guide/cluster.md
  - The model: model.md
  - The search: optimisation.md
  - API reference: api.md
  - Development:
      - Architecture: architecture.md
      - Testing: testing.md
  - Results:
      - The paper-scale study: results/paper-scale/README.md
      - The long reference run: results/reference-1000x200/README.md
      - The best found since: results/best-found/README.md
  - Lab notebook:
      - notebook/index.md
      - notebook/2026-12-13-speed-first-model.md
      - notebook/2026-12-13-paper-preset-throughput.md
      - notebook/2026-12-14-h-sign-and-total-force.md
      - notebook/2026-12-14-paper-designs.md
      - notebook/2026-12-14-numerical-convergence.md
      - notebook/2026-12-14-speed-current-model.md
      - notebook/2026-12-14-tendon-friction.md
      - notebook/2026-12-14-robustness.md
      - notebook/2026-12-14-studies-of-the-model.md
      - notebook/2026-12-14-issue-9-speed-first-round.md
      - notebook/2026-12-14-old-quick-five-seeds.md
      - notebook/2026-12-14-search-quality-100x40.md
      - notebook/2026-12-14-population-collapse-epsilon.md
      - notebook/2026-12-14-quick-five-seeds-linear-eps.md
      - notebook/2026-12-14-long-reference-run.md
      - notebook/2026-12-14-eps-schedule-cp4.md
      - notebook/2026-12-15-issue-9-speed-second-round.md
      - notebook/2026-12-15-log-stiffness.md
      - notebook/2026-12-15-decision-crowding.md
      - notebook/2026-12-15-islands-surrogate-mirror-shrinking.md
      - notebook/2026-12-15-budget-the-criterion-needs.md
      - notebook/2026-12-16-contact-friction.md
      - notebook/2026-12-16-last-bits.md
      - notebook/2026-12-17-newton-steps.md
      - notebook/2026-12-17-blas-free-static-solve.md
      - notebook/2026-12-17-cmaes-polish.md
      - notebook/2026-12-22-standard-preset-360x190.md
      - notebook/2026-12-22-standard-preset-400x180.md
      - notebook/2026-12-22-standard-inside-10-minutes.md
      - notebook/2026-12-23-loading-path.md
      - notebook/2026-12-23-buildable-designs.md
      - notebook/2026-12-23-closing-speed-constraint.md
      - notebook/2026-12-24-closing-speed-of-the-answers.md
      - notebook/2026-12-24-the-objects-weight.md
      - notebook/2026-12-24-a-cheaper-slow-close.md
      - notebook/2026-12-24-the-weightless-slow-close.md
      - notebook/2026-12-24-warm-solves-and-tangent-drops.md
      - notebook/2026-12-24-the-reference-remade.md
