"""What the machine computes natively, how many cores a run may use, and the record of it that
results and benches carry.

One capability check, ``native_bf16``, decides ``planner.precision=auto``: bf16 where
the device has bf16 arithmetic (x86 CPUs with avx512_bf16 or AMX, CUDA GPUs that
compute it), fp32 elsewhere, where bf16 is emulated and slower than fp32.
"""
from __future__ import annotations

import os
import platform
import re
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Iterable

if TYPE_CHECKING:  # annotations only: the config checks import this module before torch loads
    import torch

CPUINFO = Path("/proc/cpuinfo")
BF16_FLAGS = ("avx512_bf16", "amx_bf16")  # either gives the CPU bf16 matrix arithmetic
RECORDED_FLAGS = ("avx512_bf16", "amx_bf16", "amx_tile", "avx512f", "avx2")  # the ones that decide the kernels


@lru_cache(maxsize=None)
def _cpuinfo() -> tuple[str, frozenset[str]]:
    """(CPU model, feature flags) of the first processor in /proc/cpuinfo; where there
    is none (not Linux), the platform's name for the processor and no flags."""
    fields: dict[str, str] = {}
    try:
        for line in CPUINFO.read_text().splitlines():
            key, _, value = line.partition(":")
            fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    model = fields.get("model name") or platform.processor() or platform.machine()
    return model, frozenset((fields.get("flags") or fields.get("Features") or "").split())


def cpu_model() -> str:
    return _cpuinfo()[0]


def cpu_flags() -> frozenset[str]:
    return _cpuinfo()[1]


def check_device(device: str) -> None:
    """Refuse (``ValueError``, one line) a device that is not ``cpu`` or ``cuda[:index]``, or
    a CUDA device this torch does not see; torch loads only for a CUDA device."""
    if not re.fullmatch(r"cpu|cuda(:\d+)?", device):
        raise ValueError(f"device={device} is invalid: choose cpu or cuda[:index]")
    if device.startswith("cuda"):
        import torch

        if int(device.partition(":")[2] or 0) >= (visible := torch.cuda.device_count()):
            raise ValueError(f"device={device} is not available: this torch {torch.__version__} sees {visible} CUDA "
                             f"device{'s' if visible != 1 else ''}; use device=cpu, or see the README's GPU set-up")


def native_bf16(device: "torch.device | str" = "cpu", flags: Iterable[str] | None = None) -> bool:
    """Whether ``device`` computes bf16 natively: a CUDA GPU that supports it without
    emulation, or a CPU with one of ``BF16_FLAGS`` (``flags``: this CPU's, unless given)."""
    import torch

    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported(including_emulation=False)
    if device.type != "cpu":
        return False
    present = cpu_flags() if flags is None else set(flags)
    return any(flag in present for flag in BF16_FLAGS)


def machine_record(device: "torch.device | str" = "cpu") -> dict:
    """What ran the numbers: the CPU model, which of ``RECORDED_FLAGS`` it has, torch's
    vector capability and version, and the GPU where ``device`` is one."""
    import torch

    flags = cpu_flags()
    record = {
        "cpu": cpu_model(),
        "cpu_flags": {flag: flag in flags for flag in RECORDED_FLAGS},
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "torch": torch.__version__,
    }
    if torch.device(device).type == "cuda" and torch.cuda.is_available():
        record["gpu"] = torch.cuda.get_device_name(torch.device(device))
    return record


def machine_line(device: "torch.device | str" = "cpu") -> str:
    """``machine_record`` as one line, for a bench's output."""
    record = machine_record(device)
    have = [flag for flag, present in record["cpu_flags"].items() if present]
    lack = [flag for flag, present in record["cpu_flags"].items() if not present]
    gpu = f"; gpu {record['gpu']}" if "gpu" in record else ""
    return (f"machine: {record['cpu']}; flags {' '.join(have) or 'none'} (not {' '.join(lack) or '-'}); "
            f"torch {record['torch']} ({record['cpu_capability']}){gpu}")


def available_cores() -> int:
    """The cores this process may run on (its affinity where the OS says)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def torch_threads(threads: int | str) -> int:
    """The ``threads`` setting as a count: ``auto`` is the cores this process may use divided
    among the jobs running side by side: the joblib launcher's ``n_jobs`` (-1: one per core), else
    1 (a single run, Hydra's sequential sweep, or a Slurm job, whose allocation is the process's)."""
    from hydra.core.hydra_config import HydraConfig

    if threads != "auto":
        return int(threads)
    n_jobs = HydraConfig.get().launcher.get("n_jobs") if HydraConfig.initialized() else None
    side_by_side = 1 if n_jobs is None else available_cores() if int(n_jobs) < 1 else int(n_jobs)
    return max(1, available_cores() // side_by_side)
