"""Sizes and costs of a run's animation and MCAP outputs (the numbers quoted in the changelog).

    python benches/output_sizes.py [SCENARIO ...]   # default: paper-fig11-10 paper-fig11-11

For each scenario: the GIF and (when an ffmpeg is found) the MP4 at the default settings (real
time): frames, pixels, bytes, playback seconds against the run's length, seconds to write; and the
MCAP recording: bytes, messages, seconds to write. Times are wall-clock on this machine (noisy on
a shared VM: compare within one run).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import continuum_nav as cn
from continuum_nav import animation, mcaplog


def main(names: list[str]) -> None:
    from PIL import Image

    exe = animation.ffmpeg_exe()
    print(f"ffmpeg: {exe or 'none (MP4 skipped)'}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            result = cn.simulate(cn.scenarios.get(name))
            run_s = float(result.t[-1] - result.t[0])
            for fmt in ("gif", "mp4") if exe else ("gif",):
                path = Path(tmp) / f"{name}.{fmt}"
                t0 = time.perf_counter()
                n = animation.animate(result, path)
                dt = time.perf_counter() - t0
                if fmt == "gif":
                    with Image.open(path) as im:
                        px, play = im.size, n * im.info["duration"] / 1000
                else:
                    import imageio_ffmpeg

                    frames, play = imageio_ffmpeg.count_frames_and_secs(str(path))
                    px = "-"
                print(f"{name} {fmt}: {n} frames, {px} px, {path.stat().st_size / 1e6:.2f} MB, "
                      f"plays {play:.1f} s of a {run_s:.1f} s run, written in {dt:.1f} s")
            path = Path(tmp) / f"{name}.mcap"
            t0 = time.perf_counter()
            counts = mcaplog.write_mcap(result, path)
            dt = time.perf_counter() - t0
            print(f"{name} mcap: {path.stat().st_size / 1e6:.2f} MB, {sum(counts.values())} messages on "
                  f"{len(counts)} topics, written in {dt:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1:] or ["paper-fig11-10", "paper-fig11-11"])
