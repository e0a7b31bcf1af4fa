"""The settings objects (workbench/settings.py): each checks its own fields, and a result reads its
objectives through its conventions from engines that compute every variant."""

from __future__ import annotations

import numpy as np
import pytest

import workbench as wb
from workbench import Design, InputError
from workbench.road import Road

ROAD = Road(duration=10.0)


@pytest.mark.parametrize("make, match", [
    (lambda: wb.TimeFidelity(realizations=0), r"realizations = 0 .* an integer >= 1"),
    (lambda: wb.TimeFidelity(seed=-2), r"seed = -2 .* an integer >= 0"),
    (lambda: wb.TimeFidelity(initial="cold"), r"initial = 'cold' .* 'periodic', 'rest'"),
    (lambda: wb.TimeFidelity(engine="gpu"), r"engine = 'gpu'"),
    (lambda: wb.Conventions(load_factor="magnitude"), r"load_factor = 'magnitude' .* 'signed', 'absolute'"),
    (lambda: wb.Conventions(exposure_hours=30.0), r"exposure_hours = 30.0 .* at most 24 hours a day"),
    (lambda: wb.Conventions(exposure_hours=0.0), r"exposure_hours = 0.0 .* > 0"),
    (lambda: wb.Conventions(bounds=(1, 2)), r"bounds = \(1, 2\) .*workbench.vehicle.DesignBounds"),
    (lambda: wb.Execution(chunk=0), r"chunk = 0 .* an integer >= 1"),
])
def test_each_setting_refuses_a_bad_value_by_name(make, match):
    with pytest.raises(InputError, match=match):
        make()


def test_the_conventions_pick_among_variants_the_engines_all_computed():
    # One evaluation per convention on the same roads: the records are the same (the engines never see
    # the conventions), only what the objectives read differs; exactly, not to a tolerance.
    fidelity = wb.TimeFidelity(realizations=3, seed=4)
    signed = wb.evaluate(Design(), road=ROAD, fidelity=fidelity)
    absolute = wb.evaluate(Design(), road=ROAD, fidelity=fidelity,
                           conventions=wb.Conventions(stroke="absolute", load_factor="absolute"))
    for name in signed.metrics.__dataclass_fields__:
        np.testing.assert_array_equal(getattr(absolute.metrics, name), getattr(signed.metrics, name), err_msg=name)
    np.testing.assert_array_equal(absolute.objectives()[0], [signed.mean("F1")[0], signed.mean("F2_absolute")[0],
                                                             signed.mean("F3_absolute")[0]])
    assert np.all(signed.metrics.F3_absolute >= signed.metrics.F3)  # the largest |f_d| is at least the largest f_d
    assert (absolute.to_dict()["stroke_mode"], absolute.to_dict()["load_factor"]) == ("absolute", "absolute")


def test_execution_changes_no_number():
    fidelity = wb.TimeFidelity(realizations=3, seed=2)
    X = [Design(), Design(k_rear=20000.0), Design(c_seat=90.0)]
    seen = []
    whole = wb.evaluate(X, road=ROAD, fidelity=fidelity)
    pieces = wb.evaluate(X, road=ROAD, fidelity=fidelity, execution=wb.Execution(chunk=1, progress=seen.append))
    np.testing.assert_array_equal(pieces.objectives(), whole.objectives())
    assert sum(seen) == 3 * 3  # every design-realization reported once
