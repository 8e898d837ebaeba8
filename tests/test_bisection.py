"""hstop(θ) by bisection (validation/campaigns/bisection.py, kind "hstop" of a case file): the
workflow finds a known stopping height to its resolution from a bracket on either side of
it, its trials follow MercuryDPM's protocol, its state is read off the data, and
`rheo dem campaign` runs it in rounds until it is resolved."""
import json
import math

import pytest

from validation.campaigns import bisection, cases
from validation.campaigns.bisection import ARRESTED, FLOWING, HstopBisection

TABLE = '''[[case]]
kind = "hstop"
theta = 22
low = 3
high = 4
purpose = "hstop at {theta} deg"
'''


def write(tmp_path, text=TABLE):
    path = tmp_path / "cases.toml"
    path.write_text(text)
    return path


def resolve(path, hstop, rounds=20):
    """Run the workflow against a layer that stops below ``hstop`` (d) and flows above it:
    load the table, decide every new trial, until no new trial appears. (outcomes, rounds)."""
    outcomes = {}
    for round_ in range(rounds):
        new = [c for c in cases.load(path, outcomes.get) if c["name"] not in outcomes]
        if not new:
            return outcomes, round_
        for case in new:
            outcomes[case["name"]] = ARRESTED if case["overrides"]["h"] < hstop else FLOWING
    raise AssertionError(f"not resolved in {rounds} rounds")


@pytest.mark.parametrize("hstop, trials", [
    (3.3, 4),    # inside the bracket: both ends, then 3.5 and 3.25 (1 d -> 0.25 d in 2 halvings)
    (3.9, 4),
    (1.2, 6),    # below it: 3 and 4 flow, 2 and 1 are tried downwards, then 1.5 and 1.25
    (5.6, 6),    # above it: 3 and 4 stop, 5 and 6 upwards, then 5.5 and 5.75
])
def test_the_bisection_brackets_a_known_hstop_to_its_resolution(tmp_path, hstop, trials):
    outcomes, _ = resolve(write(tmp_path), hstop)
    final = HstopBisection(22, 3, 4).bracket(outcomes.get)
    assert final.state == "resolved"
    assert final.arrested < hstop < final.flowing
    assert final.width <= bisection.RESOLUTION + 1e-12  # the stopping rule, exactly
    assert len(outcomes) == trials                      # no trial more than bisection needs


def test_both_ends_run_side_by_side_then_one_midpoint_a_round(tmp_path):
    path = write(tmp_path)
    assert [c["name"] for c in cases.load(path)] == ["hstop_t22_h3", "hstop_t22_h4"]
    _, rounds = resolve(path, 3.3)
    assert rounds == 3  # ends, 3.5, 3.25


def test_a_trial_follows_mercurydpms_protocol_from_a_flowing_start(tmp_path):
    text = TABLE.replace("low = 3", "low = 3\nbox = 20\nt_max = 300")
    first = cases.load(write(tmp_path, text))[0]
    assert first["name"] == "hstop_t22_h3_L20" and first["arrest"] == "elastic"
    o = first["overrides"]
    assert o["steps"] == 3_000_000 and o["lx"] == o["ly"] == 20 and o["base"] == "standard"
    # eq. 2.3 at I = 0.3: u_s = (2/3) 0.3 sqrt(0.6 cos 22) 3^1.5, to the 3 decimals written
    assert o["u_init"] == pytest.approx(2 / 3 * 0.3 * math.sqrt(0.6 * math.cos(math.radians(22))) * 3 ** 1.5,
                                        abs=5e-4)
    assert first["bisection"] == {"theta": 22, "low": 3, "high": 4, "resolution": 0.25,
                                  "t_max": 300, "box": 20, "start": "flowing"}


def test_a_failed_or_contradictory_trial_stops_the_bisection_and_says_why():
    b = HstopBisection(22, 3, 4)
    failed = {"hstop_t22_h3": ARRESTED, "hstop_t22_h4": FLOWING, "hstop_t22_h3.5": "failed"}
    assert b.bracket(failed.get).state == "trial h = 3.5 failed"
    upside_down = {"hstop_t22_h3": FLOWING, "hstop_t22_h4": ARRESTED}
    assert b.bracket(upside_down.get).state == "not monotonic: h = 4 arrested above h = 3 flowing"
    everything_flows = {f"hstop_t22_h{h:g}": FLOWING for h in (1, 2, 3, 4)}
    assert b.bracket(everything_flows.get).state == "every layer down to h = 1 flows"


def test_a_wide_bracket_whose_thin_end_flows_moves_down_to_one_grain_not_past_it():
    # hstart(24 deg) from [4, 12]: h = 4 flowed from rest, 4 - 8 < 1 d (the thinnest layer
    # a deck builds); the next trial is 1 d, then the bisection of [1, 4]
    b = HstopBisection(24, 4, 12)
    both = {"hstop_t24_h4": FLOWING, "hstop_t24_h12": FLOWING}
    assert b.bracket(both.get).waiting == (1,)
    assert b.bracket({**both, "hstop_t24_h1": ARRESTED}.get).waiting == (2.5,)


@pytest.mark.parametrize("keys, message", [
    ("low = 4\nhigh = 3", "need 0 < low < high"),
    ("low = -1\nhigh = 3", "low = -1 is outside the allowed range"),
    ("low = 3\nhigh = 4\nresolution = 0", "resolution = 0 is outside the allowed range"),
    ("low = 3", "missing key 'high'"),
    ("low = 3\nhigh = 4\noutcome_of = 1", "unknown key 'outcome_of'"),
])
def test_a_bad_bisection_table_is_one_line_naming_the_key(tmp_path, keys, message):
    path = write(tmp_path, TABLE.replace("low = 3\nhigh = 4", keys))
    with pytest.raises(ValueError) as err:
        cases.load(path)
    assert message in str(err.value) and "case 1" in str(err.value)


def test_the_outcomes_are_read_off_the_processed_runs(tmp_path):
    for name, status in (("a", "arrested"), ("f", "finished"), ("x", "failed"), ("r", "running")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "provenance.json").write_text(json.dumps({"status": status}))
    outcome_of = bisection.outcome_in(tmp_path)
    assert [outcome_of(n) for n in "afxrz"] == [ARRESTED, FLOWING, "failed", None, None]


def test_a_pattern_selects_a_bisections_later_trials(tmp_path):
    path = write(tmp_path)
    later = {"hstop_t22_h3": ARRESTED, "hstop_t22_h4": FLOWING}
    table = cases.load(path, later.get)
    assert [c["name"] for c in cases.select(table, names=["hstop_t22_*"])][-1] == "hstop_t22_h3.5"
    with pytest.raises(ValueError, match="unknown case"):
        cases.select(table, names=["hstop_t99_*"])


def test_the_campaign_runs_the_bisection_in_rounds_until_resolved(tmp_path, monkeypatch):
    """`rheo dem campaign` with a stand-in for the job engine that "runs" each case by
    writing its processed provenance (arrested below h = 3.3): the command goes round
    after round and stops with the bracket resolved, exit 0."""
    from rheo_cli.main import main
    from validation.campaigns import jobs

    data, rounds = tmp_path / "data", []

    def run_campaign(selected, runs, data_dir, engine, table, say):
        rounds.append([c["name"] for c in selected])
        for case in selected:
            (data_dir / case["name"]).mkdir(parents=True, exist_ok=True)
            status = "arrested" if case["overrides"]["h"] < 3.3 else "finished"
            (data_dir / case["name"] / "provenance.json").write_text(json.dumps({"status": status}))
        return {c["name"]: "processed" for c in selected}

    monkeypatch.setattr(jobs, "run_campaign", run_campaign)
    code = main(["dem", "campaign", "--cases", str(write(tmp_path)), "--runs", str(tmp_path / "runs"),
                 "--data", str(data)])
    assert code == 0
    assert rounds == [["hstop_t22_h3", "hstop_t22_h4"], ["hstop_t22_h3.5"], ["hstop_t22_h3.25"]]


def test_rheo_dem_hstop_tables_each_bisection_with_its_trials(tmp_path, capsys):
    """`rheo dem hstop --json --write`: the bracket, state and trials (outcome, arrest time,
    end time, core-hours) read off processed runs, and the same table written as data."""
    from rheo_cli.main import main

    data = tmp_path / "data"
    runs = {"hstop_t22_h3": ("arrested", 906600, {"elastic": 90.52, "ke": 87.85}),
            "hstop_t22_h4": ("finished", 5000000, {"elastic": None, "ke": None})}
    for name, (status, last, times) in runs.items():
        (data / name).mkdir(parents=True)
        (data / name / "provenance.json").write_text(json.dumps(
            {"status": status, "last_step": last, "dt": 1e-4, "cores": 1, "arrest_times": times,
             "campaign": {"cpu_time_s": 360.0}}))
    assert main(["dem", "hstop", "--cases", str(write(tmp_path)), "--data", str(data), "--json", "--write"]) == 0
    table = json.loads(capsys.readouterr().out)
    (angle,) = table["angles"]
    assert (angle["arrested"], angle["flowing"], angle["state"]) == (3, 4, "waiting for h = 3.5")
    assert [(t["h"], t["outcome"], t["arrest_time"]) for t in angle["trials"]] == [(3, ARRESTED, 90.52),
                                                                                 (4, FLOWING, None)]
    assert angle["trials"][1]["end_time"] == pytest.approx(500.0) and angle["trials"][0]["core_hours"] == 0.1
    assert json.loads((data / bisection.FILE).read_text()) == table


def test_the_readme_bisection_example_is_a_valid_case_file(tmp_path):
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "dem_inputs" / "README.md").read_text()
    (example,) = [block for block in readme.split("```")[1::2] if 'kind = "hstop"' in block]
    assert [c["name"] for c in cases.load(write(tmp_path, example))] == ["hstop_t22_h3", "hstop_t22_h4"]


def test_an_hstart_bisection_tilts_layers_from_rest(tmp_path):
    """kind "hstart": the same bisection from rest (no u_init), 0.5 d and t_max = 100 by
    default, named hstart_…; "arrested" reads as "did not start"."""
    text = TABLE.replace('kind = "hstop"', 'kind = "hstart"').replace("low = 3\nhigh = 4", "low = 4\nhigh = 12")
    first, second = cases.load(write(tmp_path, text))
    assert (first["name"], second["name"]) == ("hstart_t22_h4", "hstart_t22_h12")
    assert "u_init" not in first["overrides"] and first["overrides"]["steps"] == 1_000_000
    outcomes = {}
    for _ in range(10):  # a layer starts from rest above h = 9.2
        new = [c for c in cases.load(write(tmp_path, text), outcomes.get) if c["name"] not in outcomes]
        outcomes.update({c["name"]: ARRESTED if c["overrides"]["h"] < 9.2 else FLOWING for c in new})
    final = HstopBisection(22, 4, 12, resolution=0.5, t_max=100, start="rest").bracket(outcomes.get)
    assert final.state == "resolved" and final.arrested < 9.2 < final.flowing and final.width == 0.5
