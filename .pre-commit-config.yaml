# For those who use pre-commit (https://pre-commit.com): the checks .ci/run runs (scripts/lint.sh),
# from the locked environment (`bash scripts/setup.sh` first), so the versions are the lock's.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the package)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
