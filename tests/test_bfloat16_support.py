"""The CPU's bfloat16 arithmetic read from its flags, and the warning a bfloat16 option gets without it."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from lerobot_xekbc.ebm import precision
from lerobot_xekbc.ebm.precision import cpu_has_bfloat16_arithmetic

X86 = "processor\t: 0\nvendor_id\t: AuthenticAMD\nflags\t\t: fpu sse2 avx2 fma {extra}\nbogomips\t: 4800\n"
ARM = "processor\t: 0\nBogoMIPS\t: 50.00\nFeatures\t: fp asimd sve {extra}\nCPU implementer\t: 0x41\n"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (X86.format(extra="avx512f avx512bw"), False),
        (X86.format(extra="avx512f avx512_bf16"), True),
        (X86.format(extra="amx_bf16 amx_tile"), True),
        (ARM.format(extra="i8mm"), False),
        (ARM.format(extra="i8mm bf16"), True),
        ("processor\t: 0\nmodel name\t: something without flags\n", None),
    ],
)
def test_bfloat16_arithmetic_is_read_from_the_cpu_flags(
    tmp_path: Path, text: str, expected: bool | None
) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(text)
    assert cpu_has_bfloat16_arithmetic(cpuinfo) is expected


def test_an_unreadable_cpuinfo_says_nothing(tmp_path: Path) -> None:
    assert cpu_has_bfloat16_arithmetic(tmp_path / "missing") is None


@pytest.mark.parametrize(("native", "warns"), [(False, True), (True, False), (None, False)])
def test_a_bfloat16_option_on_the_cpu_warns_only_where_it_is_emulated(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture, native: bool | None, warns: bool
) -> None:
    from lerobot_xekbc.policy import XekbcIBCConfig

    monkeypatch.setattr(precision, "cpu_has_bfloat16_arithmetic", lambda: native)
    with caplog.at_level(logging.WARNING, logger=precision.__name__):
        XekbcIBCConfig(device="cpu", use_amp=True)
        XekbcIBCConfig(device="cpu", inference_dtype="bfloat16")
        XekbcIBCConfig(device="cpu")
    messages = [r.getMessage() for r in caplog.records if r.name == precision.__name__]
    if warns:
        assert len(messages) == 2
        assert "use_amp=true" in messages[0] and "inference_dtype=bfloat16" in messages[1]
        assert all("no bfloat16 arithmetic" in m for m in messages)
    else:
        assert messages == []
