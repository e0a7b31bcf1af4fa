"""The bound (issue 36): its degenerate case, its order against every controller of the ladder, and the
active bound against the semi-active one. Short windows keep the suite on its budget: the properties hold
on any window."""

import json
import warnings

import numpy as np
import pytest

import workbench as wb
from workbench.cli.main import main
from workbench.control import Skyhook

ROAD = wb.Road(road_class="C", speed=20.0)


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", wb.NyquistWarning)
        yield


def test_a_degenerate_range_has_one_feasible_point_the_passive_car():
    """c_min = c_max = the design's damping: the semi-active bound's one feasible point is the passive
    car, whose window F1 it reproduces within 1e-4 (Ipopt's bound relaxation, 1e-8, moves a fixed
    coefficient by about that much)."""
    c = wb.Design().c_front
    result = wb.optimal_bound(road=ROAD, duration=2.0, damper=Skyhook(c_min=c, c_max=c), modes=("semi-active",))
    passive, bound = result.ladder[0], result.bounds[0]
    assert bound.status == "Solve_Succeeded"
    assert abs(bound.F1 / passive["F1"] - 1) <= 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_the_bound_is_at_or_below_every_controller_within_its_limits(seed):
    """On five seeds: each bound at or below every ladder entry that meets the same limits (1e-3
    relative, Ipopt's tolerance and its feasibility slack); the active bound, whose force limit exceeds every
    entry's force, at or below the semi-active bound. The ladder's limits are loosened by 30 % so that the
    semi-active laws meet them."""
    passive = wb.optimal_bound(road=ROAD, seed=seed, duration=1.0, modes=())
    limits = {"stroke_limit": 1.3 * passive.limits["stroke_mm"] / 1000,
              "holding_limit": 1.3 * passive.limits["road_holding"]}
    result = wb.optimal_bound(road=ROAD, seed=seed, duration=1.0, f_max=1e5, **limits)
    semi, active = result.bounds
    assert semi.status == active.status == "Solve_Succeeded"
    entries = {e["name"]: e for e in result.ladder}
    semi_laws = ("passive", "skyhook", "on-off", "groundhook", "hybrid", "add")
    within = [n for n in semi_laws if entries[n]["within_limits"]]
    assert within, "no semi-active law meets the limits: the test compares nothing"
    for name in within:
        assert semi.F1 <= entries[name]["F1"] * (1 + 1e-3), name
    for name, entry in entries.items():
        if entry["within_limits"] and name != "active bound":
            assert active.F1 <= entry["F1"] * (1 + 1e-3), name
    peak = max(np.abs(h["force"]).max() for h in result.histories.values())
    assert peak <= 1e5


def test_bound_on_the_command_line(capsys):
    """``workbench bound --json``: the bound's and the ladder's fields, by name."""
    assert main(["bound", "--duration", "1", "--mode", "active", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [b["mode"] for b in out["bound"]] == ["active"]
    assert set(out["bound"][0]) == {"mode", "F1", "F2", "F3", "status", "iterations", "seconds"}
    names = [e["name"] for e in out["ladder"] if "tuned" not in e["name"]]
    assert names == ["passive", "skyhook", "on-off", "groundhook", "hybrid", "add", "lqr", "active bound"]
    assert all(set(e) == {"name", "F1", "F2", "F3", "within_limits"} | ({"controller"} if "tuned" in e["name"]
                                                                       else set()) for e in out["ladder"])
    assert out["ladder"][-1]["F1"] < out["ladder"][0]["F1"]


def test_a_tuned_entry_is_the_best_of_its_sweep_within_the_limits():
    """The tuned skyhook and LQR: the controller, stepped again on the window, gives the entry's numbers
    (1e-12: the same stepper on the same inputs), meets the limits, and no point of its sweep that meets
    them has a lower F1."""
    from workbench.bound import LQR_SWEEP, SKYHOOK_SHARES, SKYHOOK_SWEEP, road_window, simulate_window
    result = wb.optimal_bound(road=ROAD, duration=2.0, modes=())
    entries = {e["name"]: e for e in result.ladder}
    window = road_window(wb.Design(), wb.Vehicle(), ROAD, 1, 0, 2.0)
    limits = result.limits
    ranges = [(2500.0 - a * 2000.0, 2500.0 + b * 2500.0) for a in SKYHOOK_SHARES for b in SKYHOOK_SHARES]
    sweeps = {"skyhook (tuned)": [Skyhook(c_sky=c, c_min=lo, c_max=hi) for lo, hi in ranges  # x_R's 2500 N s/m
                                  for c in SKYHOOK_SWEEP],  # in the default damper's 500-5000 N s/m
              "lqr (tuned)": [wb.LQR(tyre=t, stroke=s, force=f) for t, s, f in LQR_SWEEP]}
    assert {"skyhook (tuned)", "lqr (tuned)"} <= set(entries)  # each meets x_R's limits on this window
    for name, controllers in sweeps.items():
        runs = [simulate_window(window, c) for c in controllers]
        ok = [r["F1"] for r in runs if r["F3"] <= limits["stroke_mm"] * (1 + 1e-6)
              and r["F2"] <= limits["road_holding"] * (1 + 1e-6)]
        if name not in entries:
            assert not ok
            continue
        entry = entries[name]
        again = simulate_window(window, wb.control.controller_from_mapping(entry["controller"]))
        for k in ("F1", "F2", "F3"):
            assert abs(again[k] - entry[k]) <= 1e-12 * abs(entry[k])
        assert entry["within_limits"] and entry["F1"] == min(ok)


def test_bound_refuses_what_it_cannot_do():
    with pytest.raises(wb.InputError, match="the linear car for the bound"):
        wb.optimal_bound(vehicle=wb.Vehicle(bump_gap=0.05, bump_stiffness=1e5), duration=1.0)
    with pytest.raises(wb.InputError, match="semi-active law"):
        wb.optimal_bound(damper=wb.LQR(), duration=1.0)
    with pytest.raises(wb.InputError, match="mode"):
        wb.optimal_bound(modes=("passive",), duration=1.0)


def test_the_ladder_as_a_frame_and_a_figure():
    """The ladder's frame (F1's change from the passive car, %) and its three-panel figure."""
    result = wb.optimal_bound(road=ROAD, duration=0.5, modes=("active",))
    frame = result.to_frame()
    assert list(frame.index) == [e["name"] for e in result.ladder]
    assert frame.loc["passive", "F1 change (%)"] == 0.0
    assert frame.loc["active bound", "F1 change (%)"] == pytest.approx(
        100 * (result.bounds[0].F1 / result.ladder[0]["F1"] - 1))
    fig = result.plot()
    assert len(fig.axes) == 3 and "the bound's limit" in [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
