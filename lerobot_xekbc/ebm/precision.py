"""Whether the CPU does bfloat16 arithmetic in hardware: elsewhere autocast emulates it, slowly."""

from __future__ import annotations

import functools
import logging
from pathlib import Path

logger = logging.getLogger(__name__)

# /proc/cpuinfo flags of hardware bfloat16 arithmetic: x86 AVX512-BF16 and AMX, Arm's BF16 extension.
BFLOAT16_FLAGS = frozenset({"avx512_bf16", "amx_bf16", "bf16"})
CPUINFO = Path("/proc/cpuinfo")


@functools.cache
def cpu_has_bfloat16_arithmetic(cpuinfo: Path = CPUINFO) -> bool | None:
    """True when the CPU's flags (x86 ``flags``, Arm ``Features``) list a bfloat16 instruction set,
    False when they list none, None when ``cpuinfo`` cannot be read (not Linux)."""
    try:
        text = cpuinfo.read_text()
    except OSError:
        return None
    for line in text.splitlines():
        key, _, values = line.partition(":")
        if key.strip() in ("flags", "Features"):
            return not BFLOAT16_FLAGS.isdisjoint(values.split())
    return None


def warn_if_bfloat16_is_emulated(what: str) -> bool:
    """Log a warning that ``what`` (a bfloat16 option on the CPU) will run slower than float32 when
    the CPU has no bfloat16 arithmetic; whether it warned."""
    if cpu_has_bfloat16_arithmetic() is not False:
        return False
    logger.warning(
        "%s: this CPU has no bfloat16 arithmetic (neither AVX512-BF16 nor AMX in %s), so autocast "
        "emulates it: on an AVX2-only CPU training ran 13x and select_action 10-11x slower than in "
        "float32 (docs/policy.md). Leave it off here; it pays on GPUs and CPUs that list avx512_bf16 "
        "or amx_bf16.",
        what,
        CPUINFO,
    )
    return True
