"""A one-line description of the machine, recorded beside every benchmark figure."""

import os
import platform
import sys


def cpu_model(cpuinfo="/proc/cpuinfo") -> str:
    """The CPU's model name with its family, model and stepping numbers: a virtual machine may name only the vendor
    line ("AMD EPYC"), and CPUs of one name but another generation train other weights (README)."""
    fields = {}
    try:
        with open(cpuinfo) as f:
            for line in f:
                key, _, value = line.partition(":")
                if not key.strip() and fields:
                    break  # the first processor's block only
                fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    name = fields.get("model name") or platform.processor() or platform.machine()
    numbers = [f"{label} {fields[key]}" for label, key in (("family", "cpu family"), ("model", "model"),
                                                           ("stepping", "stepping")) if fields.get(key)]
    return f"{name} ({', '.join(numbers)})" if numbers else name


def machine_description() -> str:
    cpu = cpu_model()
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
