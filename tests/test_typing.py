"""The `_core.pyi` stub matches the compiled module (mypy stubtest)."""

import subprocess
import sys

import pytest


def test_stub_matches_runtime():
    pytest.importorskip("mypy")
    out = subprocess.run([sys.executable, "-m", "mypy.stubtest", "continuum_nav._core"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr


def test_package_type_checks():
    pytest.importorskip("mypy")
    from pathlib import Path

    pkg = Path(__file__).resolve().parents[1] / "python" / "continuum_nav"
    if not pkg.is_dir():
        pytest.skip("package sources not beside the tests")
    out = subprocess.run([sys.executable, "-m", "mypy", "--ignore-missing-imports", pkg], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
