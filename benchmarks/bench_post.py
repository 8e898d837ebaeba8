"""Cost of the dump post-processing against the bare MDAnalysis read of the same dump.

Writes a synthetic dump of 100 frames x 5000 grains (the run directory contract), then in
one process times (CPU time, best of 2) (1) the bare read: MDAnalysis Universe + iterating every frame with the
same columns the profile needs, (2) `profile_run` (header scan + read + profile), box bins
and Gaussian; and measures, in fresh processes, the peak memory of `profile_run` over
windows of 20 and 100 frames (it should not grow with the number of frames).
Targets: post-processing adds <= 25 % to the read; memory independent of frame count.
"""
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from validation.post.dumps import STRESS_COLUMNS, open_dump
from validation.post.profiles import profile_run
from support.synthetic import simple_cubic, write_run

N_FRAMES, SIDE, LAYERS = 100, 25, 8  # 25 x 25 x 8 = 5000 grains
REPEATS = 2


def make_run(directory):
    pos = simple_cubic(SIDE, SIDE, LAYERS, z0=0.5)
    n = len(pos)
    rng = np.random.default_rng(0)
    def frames():
        for k in range(N_FRAMES):
            jitter = pos + rng.normal(0, 0.02, pos.shape)
            v = rng.normal(0, 0.1, (n, 3))
            v[:, 0] += 0.3 * jitter[:, 2]
            yield dict(step=1000 * k, box=np.array([[0, SIDE], [0, SIDE], [0, LAYERS + 2.0]]),
                       positions=jitter, velocities=v,
                       virial=rng.normal(-1, 0.1, (n, 6)))
    return write_run(directory, frames()), n


def bare_read(dump):
    import MDAnalysis as mda
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = mda.Universe(str(dump), format="LAMMPSDUMP",
                         additional_columns=["radius", *STRESS_COLUMNS])
    for ts in u.trajectory:
        pass


def timed(f, *args, **kw):
    """CPU seconds of this process (the machine is shared: wall time is noisier)."""
    t = time.process_time()
    f(*args, **kw)
    return time.process_time() - t


def main():
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        run, n_atoms = make_run(Path(tmp) / "run")
        size = (run / "dump.lammpstrj").stat().st_size / 2**20
        print(f"synthetic dump: {N_FRAMES} frames x {n_atoms} grains, {size:.0f} MiB "
              f"(written in {time.perf_counter() - t:.1f} s)")
        atom_frames = N_FRAMES * n_atoms
        read, scan, box, gauss = (min(ts) for ts in zip(*[(  # best of 2, interleaved
            timed(bare_read, run / "dump.lammpstrj"),
            timed(open_dump, run / "dump.lammpstrj"),  # scan + Universe (1st frame)
            timed(profile_run, run, bin=0.5),
            timed(profile_run, run, bin=0.25, width=0.5)) for _ in range(REPEATS)]))
        print(f"bare MDAnalysis read      : {read:6.2f} s  {read / atom_frames * 1e6:5.2f} us/atom-frame")
        print(f"  (scan + open, included below: {scan:.2f} s)")
        for name, t in (("profile, box bins 0.5", box), ("profile, Gaussian 0.5", gauss)):
            print(f"{name:26s}: {t:6.2f} s  {t / atom_frames * 1e6:5.2f} us/atom-frame  "
                  f"overhead {100 * (t / read - 1):+.1f} % of the read (target <= 25 %)")

        for frames in (20, 100):
            print(f"peak memory, window of {frames:3d} frames: " + subprocess.run(
                [sys.executable, "-c", PEAK.format(run=str(run), start=1000 * (N_FRAMES - frames))],
                capture_output=True, text=True, check=True).stdout.strip())
        print(f"(one frame of the dump: {size / N_FRAMES:.1f} MiB as text, "
              f"{n_atoms * 18 * 8 / 2**20:.1f} MiB as float64)")


# Peak resident memory of one profile_run in a fresh process: the kernel's high-water
# mark is reset after the imports (/proc/self/clear_refs), so the figure is the run's.
PEAK = '''
from validation.post.profiles import profile_run
def status(key):
    return next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith(key))
open("/proc/self/clear_refs", "w").write("5")
before = status("VmRSS:")
profile_run({run!r}, bin=0.5, from_step={start})
print(f"peak RSS {{status('VmHWM:') / 1024:.0f}} MiB, {{(status('VmHWM:') - before) / 1024:+.1f}} MiB over the imports")
'''


if __name__ == "__main__":
    main()
