"""versions.machine_info on machines described by hand (a /proc/cpuinfo text, a platform without
one), each answer written out from the text (issue 34: the mutation score's survivors)."""

from __future__ import annotations

import io

import pytest

import gripperopt as g

versions = g.versions

# the start of a real two-processor /proc/cpuinfo (its lines shortened): "processor" comes before
# "model name", and the flags line ends each processor's block
CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Example CPU @ 2.00GHz
flags\t\t: fpu vme sse sse2 {flags}
bogomips\t: 4000.00

processor\t: 1
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Example CPU @ 2.00GHz
flags\t\t: fpu vme sse sse2 {flags}
"""


def _machine(monkeypatch, cpuinfo: str | None, *, processor: str = "", libc=("glibc", "2.36")) -> dict[str, str]:
    def fake_open(path, *a, **k):
        assert path == "/proc/cpuinfo", path
        if cpuinfo is None:
            raise FileNotFoundError(path)
        return io.StringIO(cpuinfo)

    monkeypatch.setattr(versions, "open", fake_open, raising=False)
    monkeypatch.setattr(versions.platform, "processor", lambda: processor)
    monkeypatch.setattr(versions.platform, "libc_ver", lambda: libc)
    return versions.machine_info()


@pytest.mark.parametrize(
    "flags, simd",
    [("avx avx2 avx512f avx512bw", "avx512f"), ("avx avx2 fma", "avx2"), ("avx", "sse")],
)
def test_machine_info_reads_the_model_and_the_simd_class_from_cpuinfo(monkeypatch, flags, simd):
    info = _machine(monkeypatch, CPUINFO.format(flags=flags))
    assert info["cpu"] == "Intel(R) Xeon(R) Example CPU @ 2.00GHz", f"got cpu {info['cpu']!r}"
    assert info["simd"] == simd, f"flags {flags!r}: got simd {info['simd']!r}, expected {simd!r}"
    assert info["libc"] == "glibc 2.36", f"got libc {info['libc']!r}"


def test_machine_info_without_a_flags_line_or_a_libc_says_unknown(monkeypatch):
    info = _machine(monkeypatch, "processor\t: 0\nmodel name\t: Some CPU\n", libc=("", ""))
    assert info == {**info, "cpu": "Some CPU", "simd": "unknown", "libc": "unknown"}, f"got {info}"


@pytest.mark.parametrize("processor, cpu", [("arm", "arm"), ("", "unknown")])
def test_machine_info_without_cpuinfo_takes_the_platforms_processor(monkeypatch, processor, cpu):
    info = _machine(monkeypatch, None, processor=processor)
    assert info["cpu"] == cpu and info["simd"] == "unknown", f"processor {processor!r}: got {info}"
