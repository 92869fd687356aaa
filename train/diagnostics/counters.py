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
returns None and the callers leave the counts out. The events are opened as one group (counted
over the same intervals), and a reading during which the kernel time-shared the machine's
counters with other users (it would scale the counts) is refused: :meth:`Counters.read` returns
None then, and the callers drop that run's counts.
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
# read_format: the group's counts with the time enabled and the time counted
_FORMAT_ENABLED, _FORMAT_RUNNING, _FORMAT_GROUP = 1 << 0, 1 << 1, 1 << 3
_IOC_ENABLE, _IOC_DISABLE, _IOC_RESET = 0x2400, 0x2401, 0x2403
_IOC_FLAG_GROUP = 1
_FD_CLOEXEC = 1 << 3                                # PERF_FLAG_FD_CLOEXEC
_ATTR_SIZE = 112                                    # PERF_ATTR_SIZE_VER5


def _attr(config: int, leader: bool) -> ctypes.Array[ctypes.c_char]:
    """A ``struct perf_event_attr`` for one hardware event of this thread in user space (the
    group's leader starts disabled; the others follow it)."""
    buf = ctypes.create_string_buffer(_ATTR_SIZE)
    struct.pack_into("IIQ", buf, 0, _PERF_TYPE_HARDWARE, _ATTR_SIZE, config)
    struct.pack_into("Q", buf, 32, _FORMAT_ENABLED | _FORMAT_RUNNING | _FORMAT_GROUP)
    flags = _EXCLUDE_KERNEL | _EXCLUDE_HV | (_DISABLED if leader else 0)
    struct.pack_into("Q", buf, 40, flags)
    return buf


class Counters:
    """Open counters (:func:`open_counters`) of the calling thread: ``read()`` the counts since
    the last ``reset()``, ``{name: count}``; ``close()`` releases them."""

    def __init__(self, fds: dict[str, int], libc: ctypes.CDLL) -> None:
        self._fds, self._libc = fds, libc
        self._leader = next(iter(fds.values()))
        self._ioctl(_IOC_ENABLE)

    def _ioctl(self, request: int) -> None:
        if self._libc.ioctl(self._leader, request, _IOC_FLAG_GROUP) != 0:
            raise OSError(ctypes.get_errno(), f"perf_event ioctl {request:#x} failed")

    def reset(self) -> None:
        """Zero every counter."""
        self._ioctl(_IOC_RESET)

    def read(self) -> dict[str, int] | None:
        """``{event: count}`` since the last :meth:`reset` (or the opening); None where the
        counters were not counting the whole time (time-shared with other users: module
        docstring)."""
        n = len(self._fds)
        raw = os.read(self._leader, 8 * (3 + n))
        nr, enabled, running, *values = struct.unpack(f"{3 + n}q", raw)
        if nr != n or running != enabled:
            return None
        return dict(zip(self._fds, values))

    def close(self) -> None:
        """Stop and release the counters."""
        if self._fds:
            self._libc.ioctl(self._leader, _IOC_DISABLE, _IOC_FLAG_GROUP)
        for fd in self._fds.values():
            os.close(fd)
        self._fds = {}

    def __enter__(self) -> Counters:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_counters(events: tuple[str, ...] = ("instructions", "cycles")) -> Counters | None:
    """Counters of ``events`` (names of :data:`_EVENTS`) for the calling thread, or None where
    the kernel or the machine refuses them (module docstring)."""
    unknown = [e for e in events if e not in _EVENTS]
    if unknown or not events:
        raise ValueError(f"unknown hardware events {unknown}; known: {sorted(_EVENTS)}")
    nr = _SYSCALL.get(platform.machine())
    name = ctypes.util.find_library("c")
    if nr is None or name is None or platform.system() != "Linux":
        return None
    libc = ctypes.CDLL(name, use_errno=True)
    libc.syscall.restype = ctypes.c_long
    libc.syscall.argtypes = [ctypes.c_long, ctypes.c_char_p, ctypes.c_int, ctypes.c_int,
                             ctypes.c_int, ctypes.c_ulong]
    libc.ioctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong]
    fds: dict[str, int] = {}
    for ev in events:
        group = next(iter(fds.values())) if fds else -1
        fd = libc.syscall(nr, _attr(_EVENTS[ev], not fds), 0, -1, group, _FD_CLOEXEC)
        if fd < 0:
            for f in fds.values():
                os.close(f)
            return None
        fds[ev] = int(fd)
    return Counters(fds, libc)
