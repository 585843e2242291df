"""Scenario loading and option checks shared by the sub-commands (``run``, ``validate``, ``view``,
``ros``): a built-in name, a benchmark case id or a scenario file -> a validated
:class:`~continuum_nav.Scenario`, or a :class:`~continuum_nav.console.Fail` with one line naming
the file (or name) and what to change.

A scenario file must be a regular file (a FIFO, a device such as ``/dev/zero`` or a folder is
refused before anything is read) of at most :data:`MAX_SCENARIO_BYTES`, in UTF-8.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import Any, Optional

from . import _core, scenarios
from ._core import Scenario
from .console import Fail, core_message

__all__ = ["MAX_SCENARIO_BYTES", "METHODS", "check_method", "looks_like_file", "load_scenario", "read_scenario_text"]

#: Navigation methods a ``--method`` option accepts.
METHODS = tuple(_core.METHODS)
#: Largest scenario file read [bytes] (16 MiB; the built-in ones are a few kB).
MAX_SCENARIO_BYTES = 16 << 20

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def looks_like_file(spec: str) -> bool:
    """Whether ``spec`` names a file rather than a built-in scenario or a case id: it ends in
    .toml or .json, contains a path separator or names an existing path."""
    p = Path(spec)
    if p.suffix.lower() in (".toml", ".json") or os.sep in spec or (os.altsep or "\0") in spec:
        return True
    try:
        return os.path.lexists(spec)
    except (OSError, ValueError):
        return False


def _os_reason(e: OSError) -> str:
    if e.errno == errno.ENAMETOOLONG:
        return "the file name is too long for the file system (at most 255 bytes per name)"
    if e.errno == errno.ENOENT:
        return "no such scenario file"
    if e.errno in (errno.EACCES, errno.EPERM):
        return "cannot read the scenario file (permission denied)"
    return f"cannot read the scenario file ({e.strerror or e})"


def read_scenario_text(spec: str) -> str:
    """The text of the scenario file ``spec``.

    Raises:
        Fail: (status 2) missing or unreadable file, a path that is not a regular file, a file over
            :data:`MAX_SCENARIO_BYTES` or not UTF-8.
    """
    try:
        st = os.stat(spec)
    except ValueError:  # an embedded NUL byte
        raise Fail(f"{spec!r}: expected a file name without NUL bytes") from None
    except OSError as e:
        raise Fail(f"{spec}: {_os_reason(e)}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = next((text for test, text in _KINDS if test(st.st_mode)), "not a regular file")
        raise Fail(f"{spec}: expected a regular .toml or .json scenario file, got {kind}")
    if st.st_size > MAX_SCENARIO_BYTES:
        raise Fail(f"{spec}: expected a scenario file of at most {MAX_SCENARIO_BYTES >> 20} MiB, got {st.st_size / 2**20:.1f} MiB")
    try:
        with open(spec, "rb") as fh:
            data = fh.read(MAX_SCENARIO_BYTES + 1)
    except OSError as e:
        raise Fail(f"{spec}: {_os_reason(e)}") from None
    if len(data) > MAX_SCENARIO_BYTES:  # it grew since the stat
        raise Fail(f"{spec}: expected a scenario file of at most {MAX_SCENARIO_BYTES >> 20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise Fail(f"{spec}: expected UTF-8 text, got byte 0x{data[e.start]:02x} at offset {e.start} (is it a scenario file?)") from None


def load_scenario(spec: str, file: bool | None = None) -> tuple[Any, str]:
    """A built-in scenario name, a benchmark case id or a path to a .toml or .json file ->
    (Scenario, label for messages).

    ``file`` forces (True) or forbids (False) reading ``spec`` as a path; by default a spec is a
    file when :func:`looks_like_file` says so.

    Raises:
        Fail: (status 2) unreadable file, invalid scenario (message prefixed with the file name),
            or unknown name (listing the known ones); (status 1) a case id whose generation fails.
    """
    if file or (file is None and looks_like_file(spec)):
        text = read_scenario_text(spec)
        try:
            return Scenario.from_file(text), spec
        except (ValueError, TypeError) as e:
            raise Fail(f"{spec}: {core_message(e)}") from None
    names = list(scenarios.names())
    if spec not in names:
        from .bench.case_ids import case_scenario, parse_case_id

        if parse_case_id(spec) is not None:  # a benchmark case id: regenerate the case
            try:
                return Scenario.from_dict(case_scenario(spec)), spec
            except (ValueError, RuntimeError) as e:
                raise Fail(f"{spec}: {core_message(e)}", code=1) from None
        shown = spec if len(spec) <= 80 else spec[:77] + "..."
        raise Fail(f"unknown scenario {shown!r}; known scenarios: {', '.join(names)} (or give a path to a .toml or "
                   ".json file, or a benchmark case id <family>-<seed>-<index> such as head-on-0-0000)")
    return scenarios.get(spec), spec


def check_method(method: Optional[str]) -> Optional[str]:
    """A ``--method`` value, normalised (lower case), or None; :class:`Fail` when unknown."""
    if method is None:
        return None
    m = method.strip().lower()
    if m not in METHODS:
        raise Fail(f"--method: expected one of {', '.join(METHODS)}, got {method!r}")
    return m
