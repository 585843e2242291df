"""The ROS 2 nodes over Fast DDS on this machine at 100 Hz: missed commands and answer latency
(tip_sensors published -> tendon_rates received, measured by the sim node) per setup, optionally
beside a CPU load that the bench starts and stops itself.

    python benches/bench_ros.py                                   # paper-fig11-8, real time, 3 setups
    python benches/bench_ros.py --setups single,fifo --load 2 --repeat 3 --block docs/ros.md
    python benches/bench_ros.py --setups fifo --load 2 --duration 600   # the 10-minute run
    python benches/bench_ros.py --scenario sinusoid-crossing --duration 120 --setups single
    python benches/bench_ros.py --rate 0                          # lockstep: as fast as the pair runs

Setups (navigator executor / sim loop, scheduling): ``single`` (SingleThreadedExecutor on both,
the sim's loop spins it until each deadline; default scheduling), ``events`` (rclpy's
EventsExecutor on both), ``thread`` (navigator single; the sim's executor spins in a thread of its
own and the tick loop waits on an event), ``fifo`` (``single`` with ``--realtime 50`` on both
nodes: SCHED_FIFO priority 50, ros2_control's convention), ``fifo-cpu`` (``fifo`` with the
navigator on CPU 1 and the sim on CPU 0). Each run is `continuum-nav ros navigator SCENARIO ...`
and `continuum-nav ros sim SCENARIO --rate R ...` as two processes
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a domain of its own). At ``--rate 1`` an answer later
than the next tick is a missed command. ``--load K``: K busy-loop processes at normal priority
(SCHED_OTHER, nice 0) run beside every run, each bounded in time and stopped by the bench.
Prints one row per run (and with ``--block FILE`` writes the table between the
``<!-- NAME:begin/end -->`` markers of FILE, NAME = --block-name); --out writes every run's metrics (JSON).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: setup -> (navigator options, sim options)
SETUPS: dict[str, tuple[list[str], list[str]]] = {
    "single": (["--executor", "single"], ["--executor", "single"]),
    "events": (["--executor", "events"], ["--executor", "events"]),
    "thread": (["--executor", "single"], ["--executor", "thread"]),
    "fifo": (["--executor", "single", "--realtime", "50"], ["--executor", "single", "--realtime", "50"]),
    "fifo-cpu": (["--executor", "single", "--realtime", "50", "--cpu", "1"],
                 ["--executor", "single", "--realtime", "50", "--cpu", "0"]),
}


def _busy(stop_at: float) -> None:  # a CPU hog at normal priority: the "busy cores" of the issue
    while time.time() < stop_at:
        pass


class _Steal:
    """Samples the VM's stolen CPU time (``/proc/stat``, all CPUs, jiffies of 1/USER_HZ s) every
    50 ms in a thread: time the hypervisor ran something else while this machine had work."""

    def __init__(self) -> None:
        import threading

        self.samples: list[tuple[float, int]] = []
        self.hz = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    @staticmethod
    def _read() -> int | None:
        try:
            fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
            return int(fields[8])  # cpu user nice system idle iowait irq softirq steal
        except (OSError, IndexError, ValueError):  # not Linux
            return None

    def _loop(self) -> None:
        while not self._stop.wait(0.05):
            v = self._read()
            if v is not None:
                self.samples.append((time.time(), v))

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)

    def stolen_ms(self, t0: float, t1: float) -> float | None:
        """Stolen CPU time [ms, summed over CPUs] between wall-clock times t0 and t1 (50 ms grain)."""
        before = [v for t, v in self.samples if t <= t0]
        after = [v for t, v in self.samples if t >= t1]
        if not before or not after:
            return None
        return (after[0] - before[-1]) * 1e3 / self.hz


def _run(env: dict[str, str], scenario: str, rate: float, duration: float | None, setup: str, out: Path) -> dict:
    nav_opts, sim_opts = SETUPS[setup]
    steal = _Steal()
    cmd = [sys.executable, "-m", "continuum_nav.cli", "ros"]
    nav = subprocess.Popen(cmd + ["navigator", scenario, *nav_opts], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        dur = [] if duration is None else ["--duration", str(duration)]
        sim = subprocess.run(cmd + ["sim", scenario, "--rate", str(rate), *dur, *sim_opts, "--metrics-out", str(out),
                                    "--quiet", "--wait", "30"], env=env, timeout=7200, stderr=subprocess.PIPE, text=True)
    finally:
        steal.stop()
        nav.send_signal(signal.SIGINT)
        _, nav_err = nav.communicate(timeout=60)
    if sim.returncode != 0:
        raise RuntimeError(f"sim exited {sim.returncode}: {sim.stderr.strip()[-2000:]}")
    m = json.loads(out.read_text())
    # What each side ran under: the sim reports its thread's policy; a navigator that was refused
    # SCHED_FIFO says so in one warning line.
    m["navigator_warnings"] = [ln for ln in nav_err.splitlines() if "warning:" in ln]
    m["stall_episodes"] = _episodes(m, steal)
    if "start_unix" in m:
        m["stolen_ms_total"] = steal.stolen_ms(m["start_unix"], m["start_unix"] + m["wall_time"])
    return m


def _episodes(m: dict, steal: _Steal) -> list[dict]:
    """Missed ticks grouped into episodes (no more than 20 ticks apart), each with its wall-clock
    window and the VM's stolen CPU time in it (+-100 ms)."""
    ticks = m.get("missed_ticks") or []
    if not ticks or "start_unix" not in m:
        return []
    slot = m["wall_time"] / max(m["ticks"], 1)
    groups: list[list[dict]] = []
    for t in ticks:
        if groups and t["tick"] - groups[-1][-1]["tick"] <= 20:
            groups[-1].append(t)
        else:
            groups.append([t])
    out = []
    for g in groups:
        a = m["start_unix"] + g[0]["tick"] * slot
        b = m["start_unix"] + (g[-1]["tick"] + 1) * slot + max(t["published_late_ms"] for t in g) * 1e-3
        out.append({"first_tick": g[0]["tick"], "missed": len(g), "published_late_ms_max": max(t["published_late_ms"] for t in g),
                    "stolen_ms": steal.stolen_ms(a - 0.1, b + 0.1)})
    return out


def _table(rows: list[dict], load: int) -> str:
    """The markdown table of the runs (one row per run, in the order run)."""
    out = ["| setup | scheduling (sim) | busy processes | run | ticks | answered | missed | latency median | p99 | max |",
           "| --- | --- | --: | --: | --: | --: | --: | --: | --: | --: |"]
    for r in rows:
        lat = r["latency_ms"]
        out.append(f"| `{r['setup']}` | {r.get('scheduling', '?')} | {load} | {r['run']} | {r['ticks']} | {r['answered']} | "
                   f"{r['missed_commands']} | {lat['median']:.2f} ms | {lat['p99']:.2f} ms | {lat['max']:.1f} ms |")
    notes = [_missed_note(r) for r in rows if r["missed_commands"]]
    return "\n".join(out) + "\n" + ("\n" + "\n".join(notes) + "\n" if notes else "")


def _missed_note(r: dict) -> str:
    """Why a run's commands were missed, from the sim's timing of them (one line)."""
    late = r.get("late_answer_latency_ms")
    ticks = r.get("missed_ticks")
    if late is None or ticks is None:  # metrics of a sim before this bench
        return f"- `{r['setup']}` run {r['run']}: {r['missed_commands']} missed ({r['stale_replies']} answers came late)"
    pub = sorted(t["published_late_ms"] for t in ticks)
    never = r["missed_commands"] - len(late)
    text = (f"- `{r['setup']}` run {r['run']}: {r['missed_commands']} missed = {len(late)} answers that came after their "
            f"tick's deadline")
    if late:
        text += f" (latency {min(late):.1f}-{max(late):.1f} ms, median {sorted(late)[len(late) // 2]:.1f} ms)"
    text += f" + {never} never timed (not answered, or later than 200 ticks)"
    if pub:
        text += (f"; their tip messages went out {pub[0]:.2f}-{pub[-1]:.2f} ms after the tick's slot began "
                 f"(median {pub[len(pub) // 2]:.2f} ms)")
    eps = r.get("stall_episodes") or []
    known = [e for e in eps if e["stolen_ms"] is not None]
    if known:
        stolen = [e for e in known if e["stolen_ms"] > 0]
        text += (f"; {len(eps)} episodes, {len(stolen)} of them with CPU time stolen by the hypervisor around them "
                 f"({sum(e['stolen_ms'] for e in stolen):.0f} ms in all; {r.get('stolen_ms_total') or 0:.0f} ms stolen "
                 f"over the whole run)")
    return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="paper-fig11-8", help="built-in scenario or .toml file")
    p.add_argument("--rate", type=float, default=1.0, help="multiple of real time (0: lockstep)")
    p.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    p.add_argument("--setups", default="single,events,thread", help="comma-separated: " + ", ".join(SETUPS))
    p.add_argument("--repeat", type=int, default=1, help="runs per setup (interleaved)")
    p.add_argument("--load", type=int, default=0, help="busy-loop processes running beside the pair")
    p.add_argument("--out", type=Path, default=None, help="write every run's metrics here (JSON)")
    p.add_argument("--block", type=Path, default=None, help="write the table into this page's block (--block-name)")
    p.add_argument("--block-name", default="ros-realtime-table", help="the block's marker name")
    p.add_argument("--explain", type=Path, default=None, help="print why the runs of a saved --out file missed commands, and stop")
    a = p.parse_args(argv)
    if a.explain:
        print(explain(json.loads(a.explain.read_text())), end="")
        return 0
    setups = [s for s in a.setups.split(",") if s]
    bad = [s for s in setups if s not in SETUPS]
    if bad:
        p.error(f"--setups: unknown {bad}, expected some of {list(SETUPS)}")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID") or str(random.randint(100, 199)))
    header = (f"{_cpu_model()}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} before, "
              f"Python {platform.python_version()}, scenario {a.scenario}, rate {a.rate:g}, "
              f"{a.load} busy processes beside, runs interleaved")
    print(f"# {header}, ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}")
    print(f"{'setup':8} {'ticks':>6} {'answered':>8} {'missed':>6} {'ticks/s':>7} {'median ms':>9} {'p99 ms':>7} "
          f"{'max ms':>7} {'tip err mm':>10} reached")
    rows = []
    hogs: list[mp.Process] = []
    if a.load:
        # bounded: the runs' real time, twice, plus start-up; the bench stops them earlier
        from continuum_nav.loading import load_scenario

        sc = load_scenario(a.scenario)[0]
        secs = (sc.duration if a.duration is None else a.duration) / (a.rate if a.rate > 0 else 1.0)
        stop_at = time.time() + 2 * (secs + 20) * a.repeat * len(setups) + 120
        hogs = [mp.Process(target=_busy, args=(stop_at,), daemon=True) for _ in range(a.load)]
        for h in hogs:
            h.start()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(a.repeat):
                for setup in setups:
                    m = _run(env, a.scenario, a.rate, a.duration, setup, Path(tmp) / f"{setup}{r}.json")
                    lat = m["latency_ms"]
                    print(f"{setup:8} {m['ticks']:6d} {m['answered']:8d} {m['missed_commands']:6d} {m['tick_rate_hz']:7.0f} "
                          f"{lat['median']:9.3f} {lat['p99']:7.3f} {lat['max']:7.3f} {m['final_tip_error'] * 1e3:10.2f} "
                          f"{m['reached']}", flush=True)
                    rows.append({"setup": setup, "load": a.load, "run": r + 1, **m})
                    for w in m["navigator_warnings"]:
                        print(f"#   navigator: {w}", flush=True)
    finally:
        for h in hogs:
            h.terminate()
    if a.out:
        a.out.write_text(json.dumps(rows, indent=2, default=str) + "\n")
    table = _table(rows, a.load)
    print(table, end="")
    if a.block:
        from continuum_nav.bench.blocks import write_block

        args = list(sys.argv[1:] if argv is None else argv)
        for opt in ("--out", "--block"):  # where the outputs went is not part of the measurement
            while opt in args:
                i = args.index(opt)
                del args[i:i + 2]
        body = f"`python benches/bench_ros.py {' '.join(args)}` on {header}:\n\n{table}"
        write_block(a.block, body, f"<!-- {a.block_name}:begin -->", f"<!-- {a.block_name}:end -->")
    return 0


def _fmt_max(v: list[float]) -> str:
    return f"{max(v):.1f} ms" if v else "-"


def explain(rows: list[dict]) -> str:
    """Why each run's commands were missed, episode by episode (``--explain FILE``: a saved --out):
    what the sim's own loop, the garbage collector and the hypervisor did around each."""
    lines = []
    for r in rows:
        eps = r.get("stall_episodes") or []
        stalls, pauses = r.get("sim_stalls") or [], r.get("gc_pauses") or []
        if "sim_stalls" not in r:
            lines.append(f"`{r['setup']}` run {r['run']}: a sim without stall timing (rerun the bench)")
            continue
        lines.append(f"`{r['setup']}` run {r['run']}: {r['missed_commands']} of {r['ticks']} missed, {len(eps)} episodes; "
                     f"sim stalls over 5 ms: {sum('work_ms' in x for x in stalls)} slow ticks of its own work, "
                     f"{sum('wait_overrun_ms' in x for x in stalls)} late wake-ups; GC pauses over 5 ms: {len(pauses)}")
        lines.append("")
        lines.append("| first tick | missed | tip message late by (max) | sim's own work (max) | late wake-up (max) | GC pause | stolen by the hypervisor |")
        lines.append("| --: | --: | --: | --: | --: | --: | --: |")
        for e in eps:
            a, b = e["first_tick"] - 2, e["first_tick"] + e["missed"] + 20
            work = [x["work_ms"] for x in stalls if "work_ms" in x and a <= x["tick"] <= b]
            wake = [x["wait_overrun_ms"] for x in stalls if "wait_overrun_ms" in x and a <= x["tick"] <= b]
            gcs = [x["ms"] for x in pauses if a <= x["tick"] <= b]
            stolen = "-" if e["stolen_ms"] is None else f"{e['stolen_ms']:.0f} ms"
            lines.append(f"| {e['first_tick']} | {e['missed']} | {e['published_late_ms_max']:.1f} ms | {_fmt_max(work)} | "
                         f"{_fmt_max(wake)} | {_fmt_max(gcs)} | {stolen} |")
        lines.append("")
    return "\n".join(lines)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return " ".join(line.split(":", 1)[1].split())
    except OSError:  # pragma: no cover - not Linux
        pass
    return platform.processor() or platform.machine()


if __name__ == "__main__":
    sys.exit(main())
