"""The process environment that ROS 2 from the package index needs, set before rclpy loads.

The ``ros-jazzy-*`` wheels put their shared libraries in ``<site-packages>/ros_*.libs`` and
``<prefix>/lib``; the dynamic loader finds them only through ``LD_LIBRARY_PATH``, which it reads
once, when a process starts. The wheels' own ``ros_wheels_bootstrapper`` (a ``.pth`` hook)
re-executes Python with that variable set, but it looks only under ``sys.prefix``: an install in
another scheme (``pip install --user``, a venv with system site packages, Debian's
``dist-packages``) or a guard variable inherited from another interpreter leaves rclpy unable to
load (``ImportError: librcl_action.so``). :func:`ensure_ros_environment` checks the directories of
the rclpy that this interpreter would import and re-executes the process once with them added.

Nothing else is needed: with the wheels, ``RMW_IMPLEMENTATION`` may stay unset (Fast DDS,
``rmw_fastrtps_cpp``, is the default and the only RMW they ship) and ``AMENT_PREFIX_PATH`` is not
read. A ``RMW_IMPLEMENTATION`` that names an RMW whose library is nowhere on the path is reported
here, in one line, rather than as rcl's multi-line failure.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import sysconfig
from pathlib import Path

__all__ = ["RosUnavailable", "ensure_ros_environment", "ros_library_dirs"]

#: Set in the re-executed process so that a second pass never loops.
_GUARD = "CONTINUUM_NAV_ROS_ENV"
#: The guard of the wheels' bootstrapper: set too, so that it does not re-execute once more.
_WHEELS_GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"


class RosUnavailable(RuntimeError):
    """rclpy (the ``ros`` extra) is not installed, or its environment cannot work."""


def _site_dir() -> Path:
    spec = importlib.util.find_spec("rclpy")  # locates the package without importing it
    if spec is None or not spec.origin:
        raise RosUnavailable("ROS 2 (rclpy) is not installed: pip install 'continuum-nav[ros]' "
                             "(or source a ROS 2 Jazzy install)")
    return Path(spec.origin).resolve().parent.parent


def ros_library_dirs() -> list[str]:
    """Directories that must be on ``LD_LIBRARY_PATH`` for the pip-installed rclpy (may be empty
    for a ROS 2 install from the distribution's packages, which sets its own paths)."""
    site = _site_dir()
    dirs = sorted(str(p) for p in site.glob("ros_*.libs") if p.is_dir())
    if not dirs:  # not the wheels: a sourced ROS 2 install, whose setup script set the paths
        return []
    # The wheels' data files (<scheme data>/lib) of whichever install scheme holds this site dir.
    for scheme in sysconfig.get_scheme_names():
        try:
            paths = sysconfig.get_paths(scheme=scheme)
        except KeyError:  # pragma: no cover - a scheme this platform cannot expand
            continue
        if Path(paths.get("purelib", "")).resolve() == site or Path(paths.get("platlib", "")).resolve() == site:
            lib = Path(paths["data"]) / "lib"
            if lib.is_dir():
                dirs.append(str(lib))
            break
    else:
        lib = Path(sys.prefix) / "lib"
        if lib.is_dir():
            dirs.append(str(lib))
    return dirs


def _check_rmw(path: list[str]) -> None:
    rmw = os.environ.get("RMW_IMPLEMENTATION", "").strip()
    if not rmw:
        return
    libname = f"lib{rmw}.so"
    search = path + [p for p in os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
    if not any((Path(d) / libname).exists() for d in search):
        raise RosUnavailable(f"RMW_IMPLEMENTATION={rmw!r}: {libname} is not on the library path "
                             "(unset it to use Fast DDS, rmw_fastrtps_cpp)")


def ensure_ros_environment() -> None:
    """Make ``import rclpy`` work in this process: re-executes it (same argv) at most once with
    the wheels' library directories on ``LD_LIBRARY_PATH``; returns when nothing is missing.

    Raises:
        RosUnavailable: rclpy is not installed, or RMW_IMPLEMENTATION names a missing RMW.
    """
    need = ros_library_dirs()
    have = [p for p in os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
    missing = [d for d in need if d not in have]
    _check_rmw(need)
    if not missing or os.environ.get(_GUARD):
        return
    env = dict(os.environ)
    env["LD_LIBRARY_PATH"] = os.pathsep.join(missing + have)
    env[_GUARD] = "1"
    env[_WHEELS_GUARD] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    argv = list(getattr(sys, "orig_argv", None) or [sys.executable, *sys.argv])
    os.execve(sys.executable, argv, env)
