"""Interactive 3D view in the browser, built on viser (``pip install 'continuum-nav[view]'``).

Modules: :mod:`.live` (the closed loop stepped in chunks), :mod:`.replay` (run folders and
benchmark cases), :mod:`.scene` (drawing a frame), :mod:`.panels` (GUI controls and plots),
:mod:`.app` (server and frame loop), :mod:`.command` (``continuum-nav view``), :mod:`.geometry`
and :mod:`.frame` (shared data). Only :mod:`.scene`, :mod:`.panels` and :mod:`.app` need viser.

>>> from continuum_nav.view.live import LiveLoop          # no viser needed
>>> import continuum_nav as cn
>>> loop = LiveLoop(cn.scenarios.get("paper-fig11-10"))
>>> loop.advance(10)
10
"""

from .frame import Frame, History
from .live import LiveLoop
from .replay import Replay, ReplayError, bench_cases, load_bench_case, load_run_dir

__all__ = ["Frame", "History", "LiveLoop", "Replay", "ReplayError", "bench_cases", "load_bench_case", "load_run_dir"]
