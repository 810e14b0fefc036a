"""A one-line description of the machine, recorded beside every benchmark figure."""

import os
import platform
import sys


def machine_description() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        pages = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        mem = f", {pages / 2**30:.0f} GiB"
    except (ValueError, OSError, AttributeError):
        pass
    gl = os.environ.get("MUJOCO_GL", "unset")
    # The torch build, where torch is loaded (every command that trains or evaluates): trained weights differ
    # between builds as between CPU models; not imported here for the commands that only read records.
    torch = sys.modules.get("torch")
    build = f", torch {torch.__version__}" if torch is not None and hasattr(torch, "__version__") else ""
    return f"{cpu}, {os.cpu_count()} cores{mem}, {platform.system()} {platform.release()}, MUJOCO_GL={gl}{build}"
