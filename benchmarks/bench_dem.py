"""DEM throughput for a dense chute of about 2000 grains (h = 17.5 d on a 10 x 10 d base),
beside the simple-shear deck (1238 grains) and the ON-DEM benchmark deck (H = 14: 3089).

The runner's own cost, as on a cluster rank, where the Python watcher shares lmp's core:
the tilted stage continued from one settled restart through the runner and through the
bare command it launches, both pinned to one core (`taskset -c`), runs of at least
--seconds (default 30) each.
- CPU: the runner's own CPU seconds while it runs LAMMPS (resource.getrusage of the
  runner process, RUSAGE_SELF) per CPU second of lmp (RUSAGE_CHILDREN); target <= 1 %.
  Its start (Python, numpy, the harness) is given apart.
- Wall: --pairs (>= 5) runner / bare pairs, alternated so that both see the same load;
  the median overhead and its spread (min, max) over the pairs; target <= 5 %.
Also the cost of the dump and profile output, the speed-up of 2 MPI ranks over 1 (not
pinned), and (--parallel) two cases of a few minutes through the local executor two at a
time against one after the other (target <= 0.6 x on 2 cores). Measure while no other DEM
runs: the load average and core count are recorded. Results go to bench_dem.json beside
this file.
    .venv/bin/python benchmarks/bench_dem.py [--seconds 30] [--pairs 5] [--parallel]
"""
import argparse
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dem_inputs import decks
from dem_inputs.engine import launch, provenance, runner

RESULTS = Path(__file__).resolve().with_name("bench_dem.json")
MIN_SECONDS, MIN_PAIRS = 30.0, 5
"""The shortest runs and fewest pairs whose figures the README may quote."""

SETUP = dict(theta=24, h=17.5, settle_steps=30000, steps=1)
OUTPUT = dict(thermo_every=100, dump_every=1000, profile_every=1000, profile_sample=100,
              restart_every=100000)
QUIET = dict(OUTPUT, dump_every=10**9, profile_every=10**9, profile_sample=10**9)


def pinned(command, core):
    """`command` bound to one core (taskset), as a cluster rank's processes are."""
    return ["taskset", "-c", str(core), *command] if core is not None else command


def children_cpu():
    """CPU seconds (user + system) of this process's waited-for children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def bare_lmp(run_dir, steps, variables, cores=1, core=None):
    """(wall s, lmp CPU s, atom count) of the command the runner would launch (bare `lmp`,
    or `mpiexec -n cores lmp`) on the chute deck, from run_dir's restart.settled; pinned
    to `core` if given."""
    env = dict(os.environ, LD_LIBRARY_PATH=str(launch.VENV_LIB), OMP_NUM_THREADS="1")
    grid = dict(px=cores, py=1)
    values = {**SETUP, **variables, **grid, "steps": steps, "inc": decks.DECK_DIR,
              "restart_from": "restart.settled"}
    command = launch.launcher_for(cores, {}).command(decks.deck_path("chute"), values, "log.bench")
    cpu, start = children_cpu(), time.perf_counter()
    subprocess.run(pinned(command, core), cwd=run_dir, env=env, check=True)
    wall = time.perf_counter() - start
    atoms = int(re.findall(r"for \d+ steps with (\d+) atoms", (Path(run_dir) / "log.bench").read_text())[-1])
    return wall, children_cpu() - cpu, atoms


def measure_runner(work, steps, cores):
    """In the pinned runner process: continue the run in `work` to `steps` through
    runner.run and print {wall_s, runner_cpu_s (its own, during the run), start_cpu_s
    (before it: Python and the harness imported), lmp_cpu_s} as JSON."""
    def own():
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return usage.ru_utime + usage.ru_stime

    started, lmp = own(), children_cpu()
    start = time.perf_counter()
    runner.run("chute", work, {"steps": steps}, cores=cores, resume=True, progress=None)
    print(json.dumps({"wall_s": time.perf_counter() - start, "runner_cpu_s": own() - started,
                      "start_cpu_s": started, "lmp_cpu_s": children_cpu() - lmp}))


def through_runner(prepared, work, steps, cores=1, core=None):
    """measure_runner's figures for the prepared run continued from its settled state in
    a runner process of its own, pinned to `core` if given (lmp inherits the binding)."""
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(prepared, work)
    command = [sys.executable, __file__, "--measure-runner", str(work), str(steps), str(cores)]
    done = subprocess.run(pinned(command, core), capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def runner_cost(prepared, root, steps, cores, pairs, core):
    """The runner against bare lmp over `pairs` alternated pairs: per pair the runner's
    figures (through_runner) and the bare wall and CPU."""
    measured = []
    for _ in range(pairs):
        run = through_runner(prepared, root / f"runner{cores}", steps, cores, core)
        wall, cpu, _ = bare_lmp(fresh_copy(prepared, root / f"lmp{cores}"), steps, OUTPUT, cores, core)
        measured.append({**run, "bare_wall_s": wall, "bare_cpu_s": cpu})
    return measured


def summary(pairs):
    """Median and (min, max) of the wall overhead over the pairs, and of the runner's
    CPU per lmp CPU second."""
    overhead = [p["wall_s"] / p["bare_wall_s"] - 1 for p in pairs]
    share = [p["runner_cpu_s"] / p["lmp_cpu_s"] for p in pairs]
    return {"wall_overhead_median": statistics.median(overhead),
            "wall_overhead_spread": [min(overhead), max(overhead)],
            "runner_cpu_per_lmp_cpu_median": statistics.median(share),
            "runner_cpu_per_lmp_cpu_spread": [min(share), max(share)],
            "runner_start_cpu_s_median": statistics.median(p["start_cpu_s"] for p in pairs)}


def steps_lasting(prepared, root, seconds):
    """Steps of the tilted stage that take about `seconds` of bare lmp (from 2000 steps)."""
    wall, _, _ = bare_lmp(fresh_copy(prepared, root / "probe"), 2000, OUTPUT)
    return max(2000, int(round(seconds * 2000 / wall / 1000)) * 1000)


def executor_speedup(root, steps):
    """(wall one after the other, wall two at a time), s, of two fresh chute cases of
    `steps` through validation.campaigns.jobs's local executor."""
    from validation.campaigns import jobs

    table = [{"name": f"bench{k}", "deck": "chute", "purpose": "bench", "steady_window": 60.0,
              "overrides": {**SETUP, **OUTPUT, "steps": steps, "seed": 11 + k}} for k in range(2)]
    walls = []
    for parallel in (1, 2):
        runs = root / f"campaign{parallel}"
        start = time.perf_counter()
        jobs.run_campaign(table, runs, root / f"data{parallel}",
                          jobs.Engine(max_parallel=parallel, poll_s=0.5), say=lambda line: None)
        walls.append(time.perf_counter() - start)
    return tuple(walls)


def fresh_copy(prepared, work):
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    shutil.copy(prepared / "restart.settled", work)
    return work


def loop_rate(log):
    """(steps/s, atoms) of the last `run` in a LAMMPS log (its 'Loop time of' line)."""
    t, _, steps, atoms = re.findall(r"Loop time of ([\d.e+-]+) on (\d+) procs for (\d+) steps "
                                    r"with (\d+) atoms", Path(log).read_text())[-1]
    return int(steps) / float(t), int(atoms)


def other_decks(root, n):
    """{label: (steps/s, atoms)} of the simple-shear deck (after a short compaction) and of
    the ON-DEM H = 14 chute from its initial file."""
    from dem_inputs.engine.initial import chute_overrides

    shear = root / "simple"
    runner.run("simple_shear", shear, {"inertial_number": 0.01, "compact_steps": 20000,
                                       "steps": n}, progress=None)
    ondem = root / "ondem"
    start = chute_overrides(decks.DECK_DIR / "ondem" / "H14.data.0")
    runner.run("chute", ondem, {**start, "theta": 21, "settle_steps": 0, "steps": n, "poly": 0,
                                **OUTPUT}, progress=None)
    return {"simple shear, I = 0.01": loop_rate(shear / "log.lammps"),
            "ON-DEM H14 chute, 21 deg": loop_rate(ondem / "log.lammps")}


def spare_core():
    """The last core this process may run on (the one the pinned runs share)."""
    return max(os.sched_getaffinity(0)) if shutil.which("taskset") else None


def settled_chute(prepared):
    """A dense chute settled in `prepared`, its provenance set back to running so that the
    runner continues it from restart.settled: (folder, its provenance)."""
    print(f"settling a dense chute in {prepared} ...", file=sys.stderr)
    runner.run("chute", prepared, {**SETUP, **OUTPUT}, progress=None)
    record = json.loads((prepared / "provenance.json").read_text())
    record["status"] = "running"
    (prepared / "provenance.json").write_text(json.dumps(record))
    for name in ("restart.a", "restart.b", "restart.last"):
        (prepared / name).unlink(missing_ok=True)
    return prepared, record


def other_measurements(root, n, parallel):
    """Steps/s of the other decks and, with `parallel`, two cases through the local executor
    2 at a time against one after the other."""
    results = {"other_decks": {}}
    for label, (rate, n_atoms) in other_decks(root, 5000).items():
        results["other_decks"][label] = {"steps_per_s": rate, "atoms": n_atoms}
        print(f"  {label:36s} {rate:8.0f} steps/s  {n_atoms * rate / 1e6:6.2f} Matom-steps/s ({n_atoms} atoms)")
    if parallel:
        one_by_one, two_at_once = executor_speedup(root, 4 * n)
        results["executor_two_at_a_time"] = two_at_once / one_by_one
        print(f"  two cases through the local executor: 2 at a time {two_at_once:.0f} s, one after the "
              f"other {one_by_one:.0f} s: {two_at_once / one_by_one:.2f} x (target <= 0.6 x on 2 free cores)")
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=MIN_SECONDS, help="shortest timed run, s")
    parser.add_argument("--pairs", type=int, default=MIN_PAIRS, help="runner / bare pairs, alternated")
    parser.add_argument("--parallel", action="store_true",
                        help="also two cases through the local executor, 2 at a time vs 1")
    parser.add_argument("--measure-runner", nargs=3, metavar=("RUN", "STEPS", "CORES"),
                        help=argparse.SUPPRESS)  # the pinned runner process (through_runner)
    args = parser.parse_args()
    if args.measure_runner:
        work, steps, cores = args.measure_runner
        return measure_runner(Path(work), int(steps), int(cores))
    core = spare_core()
    results = {"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "cores": os.cpu_count(),
               "load_before": os.getloadavg(), "pinned_to_core": core, "seconds": args.seconds,
               "pairs": args.pairs, "harness": provenance.harness_revision(),
               "quotable": args.seconds >= MIN_SECONDS and args.pairs >= MIN_PAIRS}
    print(f"load average before: {results['load_before'][0]:.2f} ({os.cpu_count()} cores); "
          f"runner and lmp pinned to core {core}")
    root = Path(tempfile.mkdtemp(prefix="bench_dem_"))
    prepared, record = settled_chute(root / "prepared")
    n = steps_lasting(prepared, root, args.seconds)
    atoms = bare_lmp(fresh_copy(prepared, root / "count"), 100, OUTPUT)[2]
    results.update(atoms=atoms, steps=n)
    print(f"dense chute: {atoms} atoms ({record['atoms']['n_flow']} flowing), {n} steps "
          f"(~{args.seconds:g} s of bare lmp), {args.pairs} runner / bare pairs, alternated")
    pairs = runner_cost(prepared, root, n, 1, args.pairs, core)
    results["one_core"] = {"pairs": pairs, **summary(pairs)}
    one = results["one_core"]
    low, high = one["wall_overhead_spread"]
    print(f"  lmp and runner on one core: wall overhead {one['wall_overhead_median']:+.1%} median "
          f"({low:+.1%} to {high:+.1%}; target <= 5 %); the runner's own CPU "
          f"{one['runner_cpu_per_lmp_cpu_median']:.2%} of lmp's (target <= 1 %), plus "
          f"{one['runner_start_cpu_s_median']:.1f} s to start")
    if not results["quotable"]:
        print(f"  (runs shorter than {MIN_SECONDS:g} s or fewer than {MIN_PAIRS} pairs: not for the README)")
    bare_one = statistics.median(p["bare_wall_s"] for p in pairs)
    two = runner_cost(prepared, root, n, 2, 1, None)[0]
    t_quiet = bare_lmp(fresh_copy(prepared, root / "quiet"), n, QUIET)[0]
    results.update(output_cost=bare_one / t_quiet, two_ranks_speedup=bare_one / two["bare_wall_s"],
                   matom_steps_per_s=atoms * n / bare_one / 1e6)
    print(f"  {atoms * n / bare_one / 1e6:6.2f} Matom-steps/s bare on one core; output cost (dump every "
          f"1000, profile every 1000, thermo every 100 vs none): {results['output_cost']:.3f} x")
    print(f"  2 MPI ranks vs 1 (not pinned): speed-up {results['two_ranks_speedup']:.2f} x")
    results.update(other_measurements(root, n, args.parallel))
    results["load_after"] = os.getloadavg()
    print(f"load average after: {results['load_after'][0]:.2f}; results in {RESULTS}")
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    shutil.rmtree(root)


if __name__ == "__main__":
    main()
