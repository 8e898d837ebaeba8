"""Opt-in per-test CPU time: ``pytest --cpu-time=FILE`` writes, for every test, the user +
system CPU seconds (s) spent by the pytest process and by the child processes it waited
for (``resource.getrusage`` RUSAGE_SELF and RUSAGE_CHILDREN deltas), set-up, call and
tear-down included, to FILE (JSON: nodeid -> {"setup", "call", "teardown", "total", "wall"};
"wall" is the wall seconds of the three phases, for telling waiting from computing), and
prints the 25 most expensive tests and the sum.

CPU time, not wall time: on a loaded machine wall time measures the load, while the CPU
a test needs does not change; on an idle machine with W workers the suite's wall time is
about (sum of CPU) / W, and never below the most expensive single test. A session
fixture's cost is booked to the first test that asks for it. Under pytest-xdist every
worker measures its own tests and the controller collects the numbers from the reports.
Grandchildren are counted only when their parent waited for them (a pip or kernel
process does).
"""
import json
import resource
import time

import pytest

_PHASES = ("setup", "call", "teardown")


def pytest_addoption(parser):
    parser.addoption("--cpu-time", metavar="FILE", default=None,
                     help="write every test's CPU seconds (process + children) to FILE "
                          "(JSON) and print the 25 most expensive")


def _cpu_seconds():
    """User + system CPU seconds (s) of this process and of its waited-for children."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _enabled(config):
    return bool(config.getoption("--cpu-time", default=None))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    if _enabled(item.config):
        item._cpu_mark, item._wall_mark = _cpu_seconds(), time.monotonic()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    if not _enabled(item.config) or not hasattr(item, "_cpu_mark"):
        return
    now, wall = _cpu_seconds(), time.monotonic()
    properties = outcome.get_result().user_properties
    properties.append((f"cpu_{call.when}", now - item._cpu_mark))
    properties.append((f"wall_{call.when}", wall - item._wall_mark))
    item._cpu_mark, item._wall_mark = now, wall


_STORE = {}   # nodeid -> {phase: CPU seconds}, filled where the reports arrive
_WALL = {}    # nodeid -> wall seconds (s), all three phases


def pytest_runtest_logreport(report):
    for name, seconds in report.user_properties:
        if isinstance(name, str) and name.startswith("cpu_") and name[4:] in _PHASES:
            _STORE.setdefault(report.nodeid, {})[name[4:]] = seconds
        elif isinstance(name, str) and name.startswith("wall_") and name[5:] in _PHASES:
            _WALL[report.nodeid] = _WALL.get(report.nodeid, 0.0) + seconds
    if report.when == "teardown" and _PARTIAL:   # a line per finished test, as they end
        with open(_PARTIAL[0], "a") as out:
            out.write(json.dumps([report.nodeid, _STORE.get(report.nodeid, {}),
                                  _WALL.get(report.nodeid)]) + "\n")


_PARTIAL = []   # FILE.partial where the controller writes (not in an xdist worker)


def pytest_configure(config):
    if _enabled(config) and not hasattr(config, "workerinput"):
        _PARTIAL.append(config.getoption("--cpu-time") + ".partial")
        open(_PARTIAL[0], "w").close()


def pytest_terminal_summary(terminalreporter, config):
    if not _enabled(config) or hasattr(config, "workerinput"):
        return
    rows = {nodeid: {**phases, "total": sum(phases.values()), "wall": _WALL.get(nodeid)}
            for nodeid, phases in _STORE.items()}
    with open(config.getoption("--cpu-time"), "w") as out:
        json.dump(rows, out, indent=1, sort_keys=True)
    ranked = sorted(rows.items(), key=lambda row: -row[1]["total"])
    total = sum(row["total"] for row in rows.values())
    terminalreporter.section("CPU seconds per test (process + children)")
    terminalreporter.write_line("     CPU      wall  test")
    for nodeid, row in ranked[:25]:
        terminalreporter.write_line(f"{row['total']:8.1f}  {row['wall'] or 0:8.1f}  {nodeid}")
    wall = sum(row["wall"] or 0 for row in rows.values())
    terminalreporter.write_line(f"{total:8.1f}  {wall:8.1f}  total over {len(rows)} tests")
