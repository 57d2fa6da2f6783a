"""A line describing the machine, for benchmark outputs."""

from __future__ import annotations

import os
import platform


def machine_description() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import torch

    mem = None
    try:
        mem = round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)
    except (ValueError, OSError, AttributeError):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": mem, "torch_threads": torch.get_num_threads(),
            "torch": torch.__version__, "python": platform.python_version(),
            "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None}


def machine_line() -> str:
    m = machine_description()
    return (f"{m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, torch {m['torch']} "
            f"({m['torch_threads']} threads){', GPU ' + m['gpu'] if m['gpu'] else ', no GPU'}")
