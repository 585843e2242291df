"""The bad-input findings of issue 14, one by one: each is now a one-line ValueError/TypeError
naming the argument or key path (sizes that used to abort the interpreter run in a subprocess,
so that a regression fails this test instead of killing the suite)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import continuum_nav as cn
from continuum_nav import _core

R = cn.Robot.uniform()
MINIMAL = "[[goals]]\nposition = [0.05, 0.0, 0.25]\n"


def test_unbounded_sizes_are_value_errors_not_aborts():
    code = textwrap.dedent(f"""
        import continuum_nav as cn
        R = cn.Robot.uniform()
        calls = [
            ("segments", lambda: cn.Robot.uniform(segments=10**9)),
            ("segments", lambda: cn.Robot.uniform(segments=2**40)),
            ("psp_per_segment", lambda: cn.Navigator(R, psp_per_segment=10**9)),
            ("points_per_segment", lambda: R.backbone_sigmas(10**11)),
            ("points_per_segment", lambda: R.backbone(R.tendon_limits.mean(axis=1), 10**9)),
            ("segments", lambda: cn.MultistageEKF(cn.Robot.uniform(segments=30000))),
            ("segments", lambda: cn.Robot([dict(length=0.1, tendon_offset=0.01)] * 10**6)),
            ("robot.segments", lambda: cn.Scenario.from_toml("[robot]\\nsegments = 1000000000\\n" + {MINIMAL!r})),
            ("navigator.psp_per_segment", lambda: cn.Scenario.from_toml("[navigator]\\npsp_per_segment = 1000000000\\n" + {MINIMAL!r})),
            ("sensor.points_per_obstacle", lambda: cn.Scenario.from_toml("[sensor]\\npoints_per_obstacle = 10000000000\\n" + {MINIMAL!r})),
        ]
        for key, call in calls:
            try:
                call()
            except ValueError as e:
                assert key in str(e) and "\\n" not in str(e), (key, str(e))
            else:
                raise AssertionError(key + ": accepted")
        print("ok")
    """)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stdout + p.stderr[-2000:]


@pytest.mark.parametrize(
    "call, exc, match",
    [
        # subnormal and absurd geometry
        (lambda: cn.Robot.uniform(tendon_offset=5e-324), ValueError, r"^segments\[0\]\.tendon_offset: expected at least 1e-6 m, got 5e-324$"),
        (lambda: cn.Robot.uniform(length=1e-9), ValueError, r"^segments\[0\]\.length: expected at least 1e-4"),
        (lambda: cn.Robot.uniform(length=1e9), ValueError, r"^segments\[0\]\.length: expected at most 1e2"),
        (lambda: cn.Robot.uniform(radius=float("nan")), ValueError, r"^segments\[0\]\.radius"),
        (lambda: cn.Robot.uniform(tendon_max=0.5), ValueError, r"^segments\[0\]\.tendon_max: expected at most length"),
        (lambda: cn.Scenario.from_toml("[robot]\ntendon_offset = 5e-324\n" + MINIMAL), ValueError, r"^scenario: robot\.tendon_offset: expected at least 1e-6 m"),
        # NaN/inf never out
        (lambda: R.tips([1e300, -1e300, 0, 0, 0, 0, 0, 0, 0]), ValueError, r"^q: expected tendon deviations within \(-length, length\]"),
        (lambda: R.position(np.full(9, 0.2), 3.0), ValueError, r"^q: expected tendon deviations within"),
        (lambda: R.tendons([[1e300, 0, 0.1]] * 3), ValueError, r"^config: expected a configuration"),
        (lambda: _core.electric_velocity(0.01, [1, 0, 0], eta=float("nan")), ValueError, r"^eta: expected a non-negative finite number, got NaN$"),
        (lambda: _core.electric_velocity(0.01, [1e300, 0, 0]), ValueError, r"^away: expected a unit vector"),
        (lambda: _core.magnetic_force([0.01, 0, 0], [0, 0, 1], rb=float("inf")), ValueError, r"^rb:"),
        (lambda: cn.Spheres([[0, 0, float("nan"), 0.01]]), ValueError, r"^spheres: expected finite numbers"),
        (lambda: cn.PointCloud([[0, 0, 1e300]]), ValueError, r"^points: expected coordinates within \+-1e6"),
        (lambda: _core.clearance(R, np.zeros(9), [[0, 0, float("nan"), 0.01]]), ValueError, r"^spheres:"),
        (lambda: _core.spheres_at([{"center": [0, 0, 0.1], "radius": float("nan")}], [0.0]), ValueError, r"^scenario: obstacles\[0\]\.radius"),
        (lambda: _core.spheres_at([{"center": [0, 0, 0.1], "radius": 0.01, "sinusoid": {"amplitude": [0.01, 0, 0], "period": 1.0}}], [1e308]),
         ValueError, r"^t: expected times within"),
        (lambda: cn.MultistageEKF(R, process_noise=1e308), ValueError, r"^process_noise: expected at most 1e6"),
        (lambda: cn.Navigator(R, eta=1e300), ValueError, r"^eta: expected at most 1e6"),
        # wrong error types: no OverflowError, no RuntimeError
        (lambda: R.backbone_sigmas(-2), ValueError, r"^points_per_segment: expected a count in \[1, 10000\], got -2$"),
        (lambda: cn.Robot.uniform(2**64), ValueError, r"^segments: expected a count in \[1, 100\], got 18446744073709551616$"),
        (lambda: cn.Robot.uniform(length=10**400), ValueError, r"^segments\[0\]\.length: expected a positive finite number, got inf$"),
        (lambda: _core.simulate(cn.Scenario.from_toml("duration = 0.05\n" + MINIMAL), seed=2**64), ValueError, r"^seed: expected an integer in \[0, 2\*\*64\)"),
        (lambda: cn.simulate(cn.Scenario.from_toml("duration = 0.05\n" + MINIMAL), seed=2**64), ValueError, r"^seed:"),
        (lambda: cn.Navigator(R, goal=(1e308, 0, 0.25)), ValueError, r"^goal: expected coordinates within \+-1e6, got 1e308 at index 0$"),
        # complex, masked, bool
        (lambda: R.tips(np.zeros(9) + 0.01j), TypeError, r"^q: expected an array of real numbers, got complex numbers$"),
        (lambda: R.tips(np.ma.masked_array(np.zeros(9), mask=[1] + [0] * 8)), TypeError, r"^q: expected an array of real numbers, got a masked array"),
        (lambda: R.tips([True] * 9), TypeError, r"^q: expected an array of real numbers, got bools$"),
        (lambda: R.position(np.zeros(9), True), TypeError, r"^sigma: .*got a bool$"),
        (lambda: R.position(np.zeros(9), 1j), TypeError, r"^sigma:"),
        (lambda: cn.Robot.uniform(length=True), TypeError, r"^length: expected a real number, got a bool"),
        (lambda: cn.Robot.uniform(segments=3.0), TypeError, r"^segments: expected an integer, got float$"),
        (lambda: cn.Robot([dict(length=True, tendon_offset=0.01)]), TypeError, r"^segments\[0\]\.length: expected a real number, got a bool"),
        (lambda: cn.MultistageEKF(R, dt=np.bool_(True)), TypeError, r"^dt: expected a real number, got a bool"),
        (lambda: _core.electric_velocity(True, [1, 0, 0]), TypeError, r"^rho: expected a real number"),
        (lambda: cn.Navigator(R, gain=True), TypeError, r"^gain: expected a number, got a bool$"),
        (lambda: cn.Scenario.from_dict({"dt": True, "goals": [{"position": [0.05, 0, 0.25]}]}), ValueError, r"^scenario: dt: expected a number, got a bool$"),
        (lambda: _core.spheres_at([{"center": [0, 0, 0.1], "radius": True}], [0.0]), ValueError, r"^obstacles\[0\]\.radius: expected a number"),
        # plain-data values: numpy's complex and bool scalars would convert silently
        (lambda: cn.Navigator(R, gain=np.complex128(2 + 1j)), TypeError, r"^gain: expected a real number, got a complex number$"),
        (lambda: cn.Navigator(R, gain=2 + 0j), TypeError, r"^gain: expected a real number, got a complex number$"),
        (lambda: cn.Navigator(R, gain=np.bool_(True)), TypeError, r"^gain: expected a number, got a bool$"),
        (lambda: cn.Scenario.from_dict({"dt": np.complex128(0.01), "goals": [{"position": [0.05, 0, 0.25]}]}), ValueError, r"^scenario: dt: expected a real number, got a complex number$"),
        # the tracker and the supervisor
        (lambda: cn.SphereTracker(memory=np.complex128(0.5)), TypeError, r"^memory: expected a real number"),
        (lambda: cn.SphereTracker(noise_window=2.5), TypeError, r"^noise_window: expected an integer, got float$"),
        (lambda: cn.SphereTracker().update([[0, 0, 0.1, 0.01]], 0.01, keys=[-1]), ValueError, r"^keys\[0\]: expected an integer in \[0, 2\*\*64\)"),
        (lambda: cn.SphereTracker().update([[0, 0, 0.1, 0.01]], True), TypeError, r"^dt: expected a real number, got a bool"),
        (lambda: cn.Supervisor(np.zeros(9), 0.0), ValueError, r"^dt: expected a positive"),
        (lambda: cn.Supervisor(np.zeros(9) + 1j, 0.01), TypeError, r"^q0: expected an array of real numbers"),
    ],
)
def test_bad_value_is_a_named_one_line_error(call, exc, match):
    with pytest.raises(exc, match=match) as e:
        call()
    assert type(e.value) is exc and "\n" not in str(e.value)


def test_scenario_errors_name_their_key_path():
    cases = {
        MINIMAL + "[[obstacles]]\ncenter = [0.0, 0.0]\nradius = 0.01\n": "scenario: obstacles[0].center: invalid length 2",
        "[robot]\nlength = 0.1 = 2\n" + MINIMAL: "scenario: robot.length: ",
        MINIMAL + "[[goals]]\nposition = [0.0, 0.0, 0.2\n": "scenario: goals[1].position: ",
        "dt = 0.01\n": "scenario: goals: missing field 'goals'",
        "dt = 0.01\ndt = 0.02\n" + MINIMAL: "scenario: dt: duplicate key",
    }
    for text, start in cases.items():
        with pytest.raises(ValueError) as e:
            cn.Scenario.from_toml(text)
        assert str(e.value).startswith(start), (text, str(e.value))


@pytest.mark.parametrize("form", ["toml", "json", "dict"])
def test_a_nan_phase_fails_in_validate(form):
    obstacle = {"center": [0, 0, 0.1], "radius": 0.01, "sinusoid": {"amplitude": [0.01, 0, 0], "period": 1.0, "phase": float("nan")}}
    d = {"duration": 0.05, "goals": [{"position": [0.05, 0, 0.25]}], "obstacles": [obstacle]}
    toml = MINIMAL + "[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.01\nsinusoid = { amplitude = [0.01, 0, 0], period = 1.0, phase = nan }\n"
    import json

    make = {"toml": lambda: cn.Scenario.from_toml(toml), "json": lambda: cn.Scenario.from_json(json.dumps(d)), "dict": lambda: cn.Scenario.from_dict(d)}[form]
    with pytest.raises(ValueError, match=r"^scenario: obstacles\[0\]\.sinusoid\.phase"):
        make()


@pytest.mark.parametrize(
    "make",
    [
        lambda: cn.Scenario.from_toml("robot = [2, 0.5]\n" + MINIMAL),
        lambda: cn.Scenario.from_json('{"robot": [2, 0.5], "goals": [{"position": [0.05, 0, 0.25]}]}'),
        lambda: cn.Scenario.from_dict({"robot": [2, 0.5], "goals": [{"position": [0.05, 0, 0.25]}]}),
        lambda: cn.Scenario.from_dict({"goals": [[[0.05, 0, 0.25]]]}),
        lambda: cn.Scenario.from_dict({"goals": [{"circle": [[0, 0, 0.25], 0.02, 10.0]}]}),
        lambda: cn.Scenario.from_dict({"navigator": ["guarded"], "goals": [{"position": [0.05, 0, 0.25]}]}),
        lambda: cn.Scenario.from_dict({"goals": [{"position": [0.05, 0, 0.25]}], "obstacles": [[[0, 0, 0.1], 0.01]]}),
    ],
)
def test_tables_are_not_read_positionally(make):
    with pytest.raises(ValueError, match=r"^scenario: (robot|goals\[0\]|goals\[0\]\.circle|navigator|obstacles\[0\]): "):
        make()


def test_tables_by_name_still_parse():
    s = cn.Scenario.from_dict({"robot": {"segments": 2, "length": 0.05}, "goals": [{"circle": {"center": [0, 0, 0.09], "radius": 0.01, "period": 5.0}}]})
    assert s.robot().n_segments == 2 and cn.Scenario.from_toml(s.to_toml()) == s
