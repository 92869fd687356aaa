"""Hardware counters of the calling thread (Linux ``perf_event_open``): user-space
instructions and cycles, for measurements that another process on the machine cannot inflate.

An instruction count is the same, run after run, whatever else the machine runs (within a few
per mille: interrupts, page faults); a time is not, on a shared machine. So ``washout-gym
benchmark stages`` prints, beside its times, the instructions per member of each stage: the
measure to compare two versions of the compiled step by, where their times are within the
machine's noise. Cycles move with the load (caches and memory shared with other processes)
but not with a lost time slice.

Where the kernel refuses the counters (no PMU in the virtual machine, or
``/proc/sys/kernel/perf_event_paranoid`` above 2 for an unprivileged user), :func:`open_counters`
returns None and the callers leave the counts out.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform
import struct

_SYSCALL = {"x86_64": 298, "aarch64": 241}
"""``perf_event_open``'s number on the architectures this module knows."""

_PERF_TYPE_HARDWARE = 0
_EVENTS = {"cycles": 0, "instructions": 1}        # PERF_COUNT_HW_CPU_CYCLES, _INSTRUCTIONS
_DISABLED, _EXCLUDE_KERNEL, _EXCLUDE_HV = 1 << 0, 1 << 5, 1 << 6
_IOC_ENABLE, _IOC_DISABLE, _IOC_RESET = 0x2400, 0x2401, 0x2403
_ATTR_SIZE = 112                                    # PERF_ATTR_SIZE_VER5


def _attr(config: int) -> ctypes.Array[ctypes.c_char]:
    """A ``struct perf_event_attr`` for one hardware event of this thread in user space."""
    buf = ctypes.create_string_buffer(_ATTR_SIZE)
    struct.pack_into("IIQ", buf, 0, _PERF_TYPE_HARDWARE, _ATTR_SIZE, config)
    struct.pack_into("Q", buf, 40, _DISABLED | _EXCLUDE_KERNEL | _EXCLUDE_HV)   # flags
    return buf


class Counters:
    """Open counters (:func:`open_counters`) of the calling thread: ``read()`` the counts since
    the last ``reset()``, ``{name: count}``; ``close()`` releases them."""

    def __init__(self, fds: dict[str, int], libc: ctypes.CDLL) -> None:
        self._fds, self._libc = fds, libc
        for fd in fds.values():
            libc.ioctl(fd, _IOC_ENABLE, 0)

    def reset(self) -> None:
        """Zero every counter."""
        for fd in self._fds.values():
            self._libc.ioctl(fd, _IOC_RESET, 0)

    def read(self) -> dict[str, int]:
        """``{event: count}`` since the last :meth:`reset` (or the opening)."""
        return {k: struct.unpack("q", os.read(fd, 8))[0] for k, fd in self._fds.items()}

    def close(self) -> None:
        """Stop and release the counters."""
        for fd in self._fds.values():
            self._libc.ioctl(fd, _IOC_DISABLE, 0)
            os.close(fd)
        self._fds = {}

    def __enter__(self) -> Counters:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_counters(events: tuple[str, ...] = ("instructions", "cycles")) -> Counters | None:
    """Counters of ``events`` (names of :data:`_EVENTS`) for the calling thread, or None where
    the kernel or the machine refuses them (module docstring)."""
    nr = _SYSCALL.get(platform.machine())
    name = ctypes.util.find_library("c")
    if nr is None or name is None or platform.system() != "Linux":
        return None
    libc = ctypes.CDLL(name, use_errno=True)
    libc.syscall.restype = ctypes.c_long
    fds: dict[str, int] = {}
    for ev in events:
        fd = libc.syscall(nr, _attr(_EVENTS[ev]), 0, -1, -1, 0)
        if fd < 0:
            for f in fds.values():
                os.close(f)
            return None
        fds[ev] = int(fd)
    return Counters(fds, libc)
