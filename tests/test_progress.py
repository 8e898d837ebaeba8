"""Progress while a DEM run builds and settles (dem_inputs/engine/runner.py): before the
production stage writes thermo rows, the runner shows LAMMPS's own last thermo line from
its log, named by the header, at most once per interval."""
import io

from dem_inputs.engine.runner import _Progress, last_thermo_line

LOG = """LAMMPS (22 Jul 2025)
run             60000
   Step          Temp          E_pair
         0   0              0
     60000   0.017817712    0
Loop time of 5.24041 on 1 procs for 60000 steps with 566 atoms
thermo          100
   Step        Atoms         v_ke
     60000         487   0
     60100         487   5.1157183e-05
"""


def test_the_last_thermo_line_is_named_by_its_own_stage_header(tmp_path):
    log = tmp_path / "log.lammps"
    log.write_text(LOG)
    assert last_thermo_line(log) == [("Step", "60100"), ("Atoms", "487"), ("v_ke", "5.1157183e-05")]
    log.write_text(LOG.split("thermo          100")[0])  # between the stages
    assert last_thermo_line(log) == [("Step", "60000"), ("Temp", "0.017817712"), ("E_pair", "0")]
    log.write_text("LAMMPS (22 Jul 2025)\nReading data file ...\n")
    assert last_thermo_line(log) is None
    assert last_thermo_line(tmp_path / "none") is None


def test_settling_progress_is_shown_once_per_interval_and_stops_with_the_first_row(tmp_path):
    log = tmp_path / "log.lammps"
    log.write_text(LOG)
    stream = io.StringIO()
    shown = _Progress(stream, tmp_path / "progress.log", 1000, every=3600)
    shown.settling(log)
    shown.settling(log)  # within the interval: nothing
    assert stream.getvalue() == "building and settling: Step 60100, Atoms 487, v_ke 5.1157183e-05\n"
    assert (tmp_path / "progress.log").read_text() == stream.getvalue()
    shown.report({"step": [100], "time": [0.01], "ke": [0.1]})  # the production stage
    shown.shown_at = None
    shown.settling(log)
    assert stream.getvalue().count("building and settling") == 1
