"""The thresholds section (validation.scoring.families.thresholds): registered by
definition, no metric, and its lines and t_max check computed from the trials."""
import numpy as np

from validation.campaigns.dem_case import DemCase
from validation.scoring.families import FAMILIES
from validation.scoring.families.thresholds import t_max_check, threshold_lines


def _trial(h, seed, arrest_time=None, t_end=500.0):
    time = np.arange(0.0, t_end + 1.0)
    ke = np.where(time < (arrest_time or 1e9), 1.0, 0.0)
    return DemCase(f"hstop_t22_h{h:g}_s{seed}", {
        "deck": "chute", "status": "arrested" if arrest_time else "finished",
        "steady": {"reached": False}, "geometry": {"theta": 22.0, "h": h},
        "parameters": {"u_init": 1.0, "base": "standard", "seed": seed, "lx": 10.0},
        "arrest_times": {"elastic": arrest_time}, "campaign": {"trial": {"theta": 22.0, "h": h}}},
        thermo={"time": time.tolist(), "ke": ke.tolist()})


def test_the_section_fits_every_trial_and_checks_t_max():
    """Arrests at 3.0-3.25 d, flows from 3.75 d, one arrest at t = 700 in a trial run to
    1000: hstop lies in the gap; judged at t = 500 that trial flowed, and the section says
    both."""
    cases = ([_trial(3.0, s, 90.0) for s in (2, 3)] + [_trial(3.25, 2, 120.0), _trial(3.5, 2, 700.0, 1000.0)]
             + [_trial(3.75, s) for s in (2, 3)] + [_trial(4.0, 2)])
    family = FAMILIES["thresholds"]
    metrics, data = family.score(cases, {}, None)
    assert metrics == []
    fit = data["fits"][0]
    assert 3.25 < fit["hstop"] < 3.75 and fit["n_trials"] == 7
    check = t_max_check(cases)[22.0]
    assert check["at_t_max"]["hstop"] < check["at_end"]["hstop"]   # 3.5 flowed to t = 500, arrested later
    text = "\n".join(threshold_lines(data))
    assert "22 deg, 10 d box: 7 trials (4 arrested), 2 seed(s)" in text and "t_max check at 22 deg" in text
