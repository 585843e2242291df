"""Real-time scheduling for the nodes (``--realtime PRIORITY``, ``--cpu N``), as a robot's control
computer runs its controller (ros2_control's convention: SCHED_FIFO, priority 50).

Applied before rclpy starts: on Linux the policy and the CPU mask belong to a thread and the
threads created afterwards inherit them, so the executor's thread and the DDS threads that
rclpy and Fast DDS create (receive, event) all run under them. Where the policy is not
permitted (no CAP_SYS_NICE, no RLIMIT_RTPRIO, not Linux) the node says so in one line and runs
on the default scheduler. The kernel's real-time throttling (``sched_rt_runtime_us``, 95 % by
default) still leaves the other processes some CPU if a node ever spins.

Default (no ``--realtime``): SCHED_FIFO at :data:`DEFAULT_PRIORITY` on a real-time kernel
(PREEMPT_RT: ``/sys/kernel/realtime`` reads 1), as ros2_control's controller manager decides;
the default scheduler elsewhere. ``--realtime 0``: the default scheduler on any kernel.

Imports without rclpy.
"""

from __future__ import annotations

import os

__all__ = ["DEFAULT_PRIORITY", "apply", "check", "default_priority", "describe", "realtime_kernel"]

#: The SCHED_FIFO priority ros2_control's controller manager uses.
DEFAULT_PRIORITY = 50


def realtime_kernel() -> bool:
    """True on a PREEMPT_RT kernel (``/sys/kernel/realtime`` reads 1)."""
    try:
        with open("/sys/kernel/realtime", encoding="ascii") as f:
            return f.read().strip() == "1"
    except OSError:
        return False


def default_priority(priority: int | None) -> int | None:
    """The priority to apply: ``priority`` as given (0: none), else :data:`DEFAULT_PRIORITY` on a
    real-time kernel and None elsewhere."""
    if priority is None:
        return DEFAULT_PRIORITY if realtime_kernel() else None
    return priority or None


def check(priority: int | None, cpu: int | None) -> None:
    """Validates the options (before anything runs).

    Raises:
        ValueError: one line naming ``--realtime`` or ``--cpu`` and what was expected.
    """
    if priority is not None and not 0 <= priority <= 99:
        raise ValueError(f"--realtime: expected a SCHED_FIFO priority 1..99 (ros2_control uses {DEFAULT_PRIORITY}; "
                         f"0: the default scheduler), got {priority}")
    if cpu is not None:
        n = os.cpu_count() or 1
        if not 0 <= cpu < n:
            raise ValueError(f"--cpu: expected a CPU index 0..{n - 1}, got {cpu}")


def apply(priority: int | None, cpu: int | None) -> list[str]:
    """Puts the calling thread (and the threads it creates later) on SCHED_FIFO at ``priority``
    (None: unchanged) and on CPU ``cpu`` (None: unchanged).

    Returns:
        One warning line per setting that could not be applied (the node runs on regardless).
    """
    warnings: list[str] = []
    if cpu is not None:
        try:
            os.sched_setaffinity(0, {cpu})
        except (AttributeError, OSError) as e:  # not Linux, or the CPU is outside this cgroup's set
            warnings.append(f"--cpu {cpu}: not applied ({_why(e)}); running on every CPU")
    if priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (AttributeError, OSError) as e:  # EPERM without CAP_SYS_NICE / RLIMIT_RTPRIO
            warnings.append(f"--realtime {priority}: SCHED_FIFO not permitted ({_why(e)}); running on the default scheduler")
    return warnings


def _why(e: BaseException) -> str:
    return e.strerror if isinstance(e, OSError) and e.strerror else type(e).__name__


def describe() -> str:
    """The calling thread's policy, priority and CPUs, e.g. ``SCHED_FIFO 50, CPUs 1``."""
    try:
        pol = os.sched_getscheduler(0)
        name = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}.get(pol, str(pol))
        prio = os.sched_getparam(0).sched_priority
        cpus = ",".join(str(c) for c in sorted(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return "default scheduler"
    return f"{name} {prio}, CPUs {cpus}" if pol != os.SCHED_OTHER else f"SCHED_OTHER, CPUs {cpus}"
