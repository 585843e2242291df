"""Where DDS may talk: the Fast DDS profile the nodes load unless told to open the network.

By default the nodes load ``fastdds_localhost.xml`` (shipped with the package): shared memory
plus one UDPv4 transport whitelisted to 127.0.0.1, the built-in transports off, so no socket is
bound on another interface (Fast DDS's defaults bind 0.0.0.0 and every host address, even with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). ``--network`` (or ``CONTINUUM_NAV_DDS=network``)
leaves Fast DDS its defaults, for a robot on another machine; a profile the user named with
``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE`` is always left alone.
Call :func:`select_profile` before ``rclpy.init`` (Fast DDS reads the variable when the first
participant is made).
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from importlib import resources
from typing import Optional

__all__ = ["ENV_SWITCH", "PROFILE_VARS", "RANGE_VAR", "localhost_profile", "select_profile"]

#: The environment switch: ``network`` opens DDS like ``--network``; ``localhost`` (default) does not.
ENV_SWITCH = "CONTINUUM_NAV_DDS"
#: ROS's discovery range: SYSTEM_DEFAULT with the profile (the profile is the whole configuration).
RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
#: The variables Fast DDS (2.x and 3.x) reads its XML profile from.
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def localhost_profile() -> str:
    """Path of the shipped localhost-only Fast DDS profile."""
    return str(resources.files(__package__).joinpath("fastdds_localhost.xml"))


def select_profile(network: bool = False, environ: Optional[MutableMapping[str, str]] = None) -> Optional[str]:
    """Points Fast DDS at the localhost profile in ``environ`` (default ``os.environ``) unless
    ``network`` is set, ``CONTINUUM_NAV_DDS=network``, or the user named a profile already.

    Returns:
        The profile now in force (None: Fast DDS's defaults).
    Raises:
        ValueError: ``CONTINUUM_NAV_DDS`` is neither ``localhost`` nor ``network``.
    """
    env = os.environ if environ is None else environ
    mode = env.get(ENV_SWITCH, "").strip().lower() or "localhost"
    if mode not in ("localhost", "network"):
        raise ValueError(f"{ENV_SWITCH}={env[ENV_SWITCH]!r}: expected 'localhost' or 'network'")
    for var in PROFILE_VARS:
        if env.get(var):
            return env[var]
    if network or mode == "network":
        return None
    path = localhost_profile()
    for var in PROFILE_VARS:
        env[var] = path
    # The profile does what the LOCALHOST range would (discovery on 127.0.0.1, 32 peers);
    # rmw_fastrtps's LOCALHOST range would add its own UDP transport on every interface.
    env[RANGE_VAR] = "SYSTEM_DEFAULT"
    return path
