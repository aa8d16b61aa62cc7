"""What machine a benchmark ran on, printed with every figure."""

from __future__ import annotations

import os
import platform
import resource
import statistics
import time
from typing import Callable


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo") as fh:
            mem = f", {int(fh.readline().split()[1]) / 2**20:.0f} GiB RAM"
    except OSError:
        pass
    import numpy
    return (f"{cpu}, {os.cpu_count()} cores{mem}; Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"{platform.system()} {platform.release()}")


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def rss_parts_mb() -> dict[str, float]:
    """What this process holds now, by kind (Linux's /proc/self/status; empty elsewhere): its
    anonymous memory, the file pages it maps (shared libraries: numba's LLVM is most of them)."""
    try:
        with open("/proc/self/status") as f:
            fields = dict(line.split(":", 1) for line in f if ":" in line)
    except OSError:
        return {}
    return {name: int(fields[key].split()[0]) / 1024 for name, key in (("anon_mb", "RssAnon"), ("file_mb", "RssFile"))
            if key in fields}


def reset_peak_rss() -> bool:
    """Start this process's peak RSS again from what it holds now (Linux: ``clear_refs`` 5); False
    where that cannot be done. For a benchmark whose own instruments (loading a checkpoint) would
    otherwise stand in the peak of what it measures."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def median_time(fn: Callable[[], object], repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def process_memory_mb(pid: int) -> dict[str, float]:
    """A live process's resident memory from /proc: ``rss`` (what `top` shows), ``pss`` (its
    fair share of pages shared with other processes, e.g. the same libraries in every robot)
    and ``private`` (pages no other process maps: what one more such process costs)."""
    out = {"rss": 0.0, "pss": 0.0, "private": 0.0}
    with open(f"/proc/{pid}/smaps_rollup") as fh:
        for line in fh:
            key, _, rest = line.partition(":")
            value = rest.split()
            if not value or not value[0].isdigit():
                continue
            kb = int(value[0]) / 1024
            if key == "Rss":
                out["rss"] = kb
            elif key == "Pss":
                out["pss"] = kb
            elif key in ("Private_Clean", "Private_Dirty"):
                out["private"] += kb
    return out
