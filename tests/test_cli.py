"""The command line: JSON contracts, acceptance figures through the CLI, and one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from workbench.cli import main
from workbench.reproduce import align_mode_shapes


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workbench", *args], capture_output=True, text=True, timeout=300)


def test_modal_json_acceptance(paper):
    out = run("modal", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    # Acceptance: 1e-4 relative (Table 10's four decimals) and 1e-4 absolute on Table 11.
    assert_allclose(data["natural_frequencies_hz"], paper["table_10_natural_frequencies_hz"], rtol=1e-4)
    ref = np.array(paper["table_11_mode_shapes_columns"])
    assert_allclose(align_mode_shapes(np.array(data["mode_shapes"]), ref), ref, atol=1e-4)
    assert np.all(np.diff(data["natural_frequencies_hz"]) > 0)


@pytest.mark.slow
def test_evaluate_json_acceptance(paper, independent):
    out = run("evaluate", "--realizations", "50", "--seed", "1", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)  # exactly one JSON object on stdout
    assert data["method"] == "time" and data["realizations"] == 50 and data["seed"] == 1
    assert set(data["design"]) == {"k_seat", "c_seat", "k_front", "c_front", "k_rear", "c_rear"}
    t8 = paper["table_8_reference_rms"]["mean"]
    for key in ("z", "zdot", "zddot"):
        assert len(data["rms"][key]["mean"]) == 8 and len(data["rms"][key]["var"]) == 8
        # 8 %: the acceptance figure (paper rounding and realization scatter).
        assert_allclose(data["rms"][key]["mean"], t8[key], rtol=0.08)
    obj = data["objectives"]
    assert_allclose(obj["F3"]["mean"], 32.87, rtol=0.10)   # acceptance: 10 %
    for name, key in (("F1", "F1_m_per_s2"), ("F2", "F2")):  # the independent figures at their stated precision
        ref = independent[key]
        assert_allclose(obj[name]["mean"], ref["value"], rtol=ref["relative_precision"])
    # factor 3: four standard deviations of the log ratio of two 50-realization sample variances
    assert 2.74e-6 / 3 < obj["F2"]["var"] < 3 * 2.74e-6
    assert "Nyquist" in out.stderr  # the warning goes to stderr, never stdout


@pytest.mark.slow
def test_evaluate_with_overrides_and_rest_start():
    out = run("evaluate", "--design", "k_seat=12000,c_front=3000", "--realizations", "2", "--duration", "10",
              "--initial", "rest", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["design"]["k_seat"] == 12000 and data["design"]["c_front"] == 3000
    assert data["design"]["k_rear"] == 17000 and data["initial"] == "rest"


def test_out_of_bounds_design_is_flagged():
    out = run("modal", "--design", "k_seat=30000", "--json")
    assert out.returncode == 0
    assert "outside the optimisation bounds in k_seat" in out.stderr


def test_human_readable_reference_table():
    out = run("reference", "--realizations", "4")
    assert out.returncode == 0, out.stderr
    for text in ("Table 10", "Table 8", "Table 9", "Table 11", "does not reproduce", "0.9759"):
        assert text in out.stdout


BAD = [
    ["evaluate", "--design", "k_seat=-1"],
    ["evaluate", "--design", "k_seat=nan"],
    ["evaluate", "--design", "c_front=inf"],
    ["evaluate", "--design", "c_front=0"],
    ["evaluate", "--design", "k_spring=1"],
    ["evaluate", "--design", "k_seat"],
    ["evaluate", "--design", "k_seat=1,,"],
    ["evaluate", "--design", "k_seat=abc"],
    ["evaluate", "--road-class", "Z"],
    ["evaluate", "--speed", "0"],
    ["evaluate", "--speed", "-20"],
    ["evaluate", "--speed", "fast"],
    ["evaluate", "--realizations", "0"],
    ["evaluate", "--realizations", "-3"],
    ["evaluate", "--realizations", "2.5"],
    ["evaluate", "--seed", "-1"],
    ["evaluate", "--dt", "0"],
    ["evaluate", "--duration", "0.001"],
    ["evaluate", "--initial", "warm"],
    ["evaluate", "--stroke", "peak"],
    ["modal", "--vehicle", "b_r=-0.5"],
    ["modal", "--vehicle", "wheelbase=-3"],
    ["modal", "--vehicle", "b_r"],
    ["modal", "--design", "k_seat=1e400"],
    ["reference", "--realizations", "zero"],
    ["frobnicate"],
    [],
    ["evaluate", "--unknown-flag"],
    ["evaluate", "--method", "periodic"],
    ["evaluate", "--method", "frequency", "--road-velocity", "difference"],
    ["compare", "--realizations", "1"],
]


def exit_code(argv) -> int:
    """main() returns the status; argparse's own errors raise SystemExit with it."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("argv", BAD, ids=[" ".join(a) or "<none>" for a in BAD])
def test_bad_input_exits_2_with_one_line(argv, capsys):
    assert exit_code(argv) == 2
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("workbench: error:"), captured.err
    assert "Traceback" not in captured.err and captured.out == ""


def test_bad_input_names_the_parameter(capsys):
    assert main(["evaluate", "--speed", "0"]) == 2
    assert "--speed" in capsys.readouterr().err
    assert main(["evaluate", "--design", "c_seat=-5"]) == 2
    assert "design.c_seat" in capsys.readouterr().err
    assert main(["evaluate", "--road-class", "Z"]) == 2
    assert "--road-class" in capsys.readouterr().err


def test_console_script_and_module_agree():
    from pathlib import Path
    exe = Path(sys.executable).with_name("workbench")  # installed beside the interpreter
    assert exe.exists(), "the console script is not installed"
    a = subprocess.run([exe, "modal", "--json"], capture_output=True, text=True, timeout=120)
    b = run("modal", "--json")
    assert json.loads(a.stdout) == json.loads(b.stdout)


def test_evaluate_frequency_json_schema(independent):
    out = run("evaluate", "--method", "frequency", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["method"] == "frequency" and data["discretisation"] == "newmark"
    for name in ("F1", "F2", "F3"):
        assert data["objectives"][name]["var"] == 0.0
    for key in ("z", "zdot", "zddot"):
        assert len(data["rms"][key]["mean"]) == 8 and data["rms"][key]["var"] == [0.0] * 8
    # Within 3 % of the independent time-domain figures (the time/frequency tolerance of the
    # frequency-domain acceptance; the expectation is noise-free, the figures are 50-realization means).
    assert_allclose(data["objectives"]["F1"]["mean"], independent["F1_m_per_s2"]["value"], rtol=0.03)
    assert_allclose(data["objectives"]["F2"]["mean"], independent["F2"]["value"], rtol=0.03)
    exact = json.loads(run("evaluate", "--method", "frequency", "--discretisation", "exact", "--json").stdout)
    assert exact["discretisation"] == "exact"


@pytest.mark.slow
def test_compare_json(tmp_path):
    out = run("compare", "--realizations", "8", "--json", "--plot", str(tmp_path))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    names = {(r["group"], r["name"]) for r in data["rows"]}
    assert ("objective", "F1") in names and ("rms zddot", "z5") in names and ("iso 2631", "vdv") in names
    assert len(data["rows"]) == 31 + 9  # 3 objectives, 3 × 8 DOF, 4 strokes; 9 ISO 2631-1 quantities (absorbed power)
    for r in data["rows"]:
        lo, hi = r["time_ci95"]
        assert lo <= r["time_mean"] <= hi
    no_estimate = {r["name"] for r in data["rows"] if r["frequency"] is None}
    assert no_estimate == {"vdv", "mtvv"}  # they need the record
    assert (tmp_path / "seat_psd.png").stat().st_size > 10_000
    assert (tmp_path / "transmissibility.png").stat().st_size > 10_000


@pytest.mark.slow
def test_evaluate_engines_through_the_cli():
    outs = {e: run("evaluate", "--realizations", "3", "--engine", e, "--json") for e in ("periodic", "recurrence")}
    data = {e: json.loads(o.stdout) for e, o in outs.items()}
    assert [data[e]["engine"] for e in data] == ["periodic", "recurrence"]
    for name in ("F1", "F2", "F3"):  # the same records by two exact methods: rounding only
        assert_allclose(data["periodic"]["objectives"][name]["mean"], data["recurrence"]["objectives"][name]["mean"],
                        rtol=1e-10)
    refused = run("evaluate", "--realizations", "3", "--engine", "periodic", "--initial", "rest")
    assert refused.returncode == 2
    assert "engine" in refused.stderr and "rest" in refused.stderr and len(refused.stderr.strip().splitlines()) <= 2


@pytest.mark.slow
def test_evaluate_realization_batches_on_dask_local():
    pytest.importorskip("distributed", reason="install the dask extra: pip install '.[dask]'")
    # 130 realizations are three blocks (64, 64 and 2 realizations) over two workers: the serial numbers.
    serial = run("evaluate", "--realizations", "130", "--json")
    dask = run("evaluate", "--realizations", "130", "--dask", "local", "--json")
    assert dask.returncode == 0, dask.stderr
    assert "Dask" in dask.stderr
    assert json.loads(dask.stdout)["objectives"] == json.loads(serial.stdout)["objectives"]


@pytest.mark.slow
def test_evaluate_a_nonlinear_vehicle():
    elements = "damper_ratio=3,bump_gap=0.03,bump_stiffness=1e5,tyre_contact=unilateral"
    out = run("evaluate", "--vehicle", elements, "--road-class", "E", "--speed", "30", "--duration", "10",
              "--realizations", "2", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["engine"] == "nonlinear" and data["road"]["road_class"] == "E"
    assert set(data["contacts"]) >= {"airborne_fraction", "lift_offs", "bump_fraction", "peak_stop_force"}
    assert max(data["contacts"]["airborne_fraction"].values()) > 0  # class E at 30 m/s lifts wheels
    refused = run("evaluate", "--vehicle", elements, "--realizations", "2", "--engine", "periodic")
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) <= 2, refused.stderr
    assert "nonlinear" in refused.stderr
    freq = json.loads(run("evaluate", "--vehicle", elements, "--method", "frequency", "--json").stdout)
    eq = freq["equivalent_linear"]  # the equivalent-linear car: settled corners, a lift-off probability
    assert eq["iterations"] >= 1 and all(v < 0 for v in eq["mean_stroke_m"].values())
    assert all(0 <= p <= 1 for p in eq["lift_probability"].values())


@pytest.mark.parametrize("argv, option", [
    (["--method", "frequency", "--realizations", "5"], "--realizations"),
    (["--method", "frequency", "--initial", "rest"], "--initial"),
    (["--method", "frequency", "--seed", "3"], "--seed"),
    (["--method", "frequency", "--engine", "recurrence"], "--engine"),
    (["--discretisation", "exact", "--realizations", "2"], "--discretisation"),
])
def test_options_of_the_other_method_are_refused(argv, option, capsys):
    assert main(["evaluate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and "applies to --method" in err[0]


def test_a_misspelt_name_gets_the_nearest_valid_one(capsys):
    from workbench import Design
    with pytest.raises(ValueError, match="did you mean k_seat"):
        Design(k_sseat=1)
    assert main(["evaluate", "--method", "frequency", "--vehicle", "body_mas=1000"]) == 2
    assert "did you mean body_mass?" in capsys.readouterr().err


def test_the_nyquist_warning_is_said_once_and_truly():
    paper = run("evaluate", "--realizations", "3", "--json")
    assert paper.stderr.count("Nyquist") == 1 and "the paper's setting" in paper.stderr
    other = run("evaluate", "--realizations", "3", "--dt", "0.02", "--duration", "50", "--json")
    assert other.stderr.count("Nyquist") == 1 and "paper" not in other.stderr


def test_time_and_frequency_json_share_their_schema():
    time = json.loads(run("evaluate", "--realizations", "2", "--json").stdout)
    freq = json.loads(run("evaluate", "--method", "frequency", "--json").stdout)
    shared = set(time) - {"contacts"}
    assert shared <= set(freq), shared - set(freq)
    assert set(freq) - set(time) == {"discretisation", "peak_stroke_mm", "crossing_rate_hz"}  # documented in README
    assert freq["initial"] is None and freq["engine"] is None and freq["wheel_lift"] == dict.fromkeys(time["wheel_lift"])
    # the time domain's one warning on the paper's grid: road harmonics above the Nyquist frequency (it aliases on
    # purpose); the frequency domain takes the lines as they are
    assert len(time["warnings"]) == 1 and "Nyquist" in time["warnings"][0] and "paper" in time["warnings"][0]
    assert freq["warnings"] == []


def test_inputs_outside_the_models_range_are_flagged():
    out = run("evaluate", "--method", "frequency", "--speed", "72", "--json")
    assert out.returncode == 0
    notes = json.loads(out.stdout)["warnings"]
    assert len(notes) == 1 and "km/h" in notes[0]
    assert len([ln for ln in out.stderr.splitlines() if ln.startswith("workbench: warning: speed")]) == 1
    huge = json.loads(run("evaluate", "--method", "frequency", "--road-class", "H", "--speed", "40", "--json").stdout)
    assert any("suspension travel" in n for n in huge["warnings"])


def test_dask_tls_options_are_validated(tmp_path, capsys):
    assert main(["evaluate", "--realizations", "2", "--dask-tls", "a,b"]) == 2
    assert "CA,CERT,KEY" in capsys.readouterr().err
    files = []
    for name in ("ca.pem", "cert.pem", "key.pem"):
        (tmp_path / name).write_text("-")
        files.append(str(tmp_path / name))
    assert main(["evaluate", "--realizations", "2", "--dask", "local", "--dask-tls", ",".join(files)]) == 2
    assert "tls://" in capsys.readouterr().err


def test_road_command_reports_class_limits_statistics_and_iri():
    data = json.loads(run("road", "--class", "C", "--length", "500", "--json").stdout)
    assert data["class_limits_m3"] == [128e-6, 512e-6] and data["roughness_m3"] == 256e-6  # ISO 8608 class C
    assert data["spatial_band_cycles_per_m"] == pytest.approx([0.011, 2.83])
    # 3 %: a 500 m profile's IRI scatters by about 1.5 % around the closed form
    assert data["iri_simulated"] == pytest.approx(data["iri"], rel=3e-2)
    by_iri = json.loads(run("road", "--iri", "2.5", "--length", "100", "--json").stdout)
    assert by_iri["iri"] == pytest.approx(2.5, rel=1e-12) and by_iri["road"]["road_class"] == "A"
    both = run("road", "--iri", "2.5", "--class", "B")
    assert both.returncode == 2 and "--iri" in both.stderr
    ev = json.loads(run("evaluate", "--iri", "2.5", "--method", "frequency", "--json").stdout)
    assert ev["road"]["roughness"] == pytest.approx(by_iri["roughness_m3"], rel=1e-12)


def test_evaluate_drives_a_measured_profile(tmp_path):
    x = np.arange(0.0, 300.0, 0.05)
    path = tmp_path / "road.csv"
    path.write_text("distance,elevation\n" + "".join(f"{a:.2f},{0.005 * np.sin(0.8 * a):.6f}\n" for a in x))
    data = json.loads(run("evaluate", "--profile", str(path), "--json").stdout)
    assert data["road"]["profile"] == str(path) and data["initial"] == "rest" and data["realizations"] == 1
    assert data["objectives"]["F3"]["mean"] > 0 and data["comfort"]["vdv"]["mean"] > 0
    refused = run("evaluate", "--profile", str(path), "--realizations", "4")
    assert refused.returncode == 2 and "--realizations" in refused.stderr


def test_road_events_from_the_command_line():
    out = run("evaluate", "--event", "hump:height=0.075,length=3.7,at=20", "--event", "cleat:height=0.02,length=0.05,at=40",
              "--flat", "--duration", "5", "--realizations", "1", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert [e["kind"] for e in data["road"]["events"]] == ["hump", "cleat"] and data["road"]["random"] is False
    assert data["engine"] == "compiled" and data["peaks"]["seat_acceleration"]["max"] > 0
    bad = run("evaluate", "--event", "hump:height=0.075,at=20")
    assert bad.returncode == 2 and "hump.length" in bad.stderr and bad.stderr.count("\n") <= 3
    freq = run("evaluate", "--event", "bump:height=0.05,length=0.5,at=10", "--method", "frequency")
    assert freq.returncode == 2 and "time domain" in freq.stderr


def test_an_owners_refusal_names_the_option_as_the_command_spells_it(capsys):
    # The road class is checked once, by Road; each command names it by its own option.
    assert main(["road", "--class", "Z"]) == 2
    assert "--class = 'Z' is invalid: expected one of A, B, C, D, E, F, G, H" in capsys.readouterr().err
    assert main(["evaluate", "--road-class", "q", "--method", "frequency"]) == 2
    assert "--road-class = 'q' is invalid: expected one of A, B" in capsys.readouterr().err
    assert main(["evaluate", "--exposure", "30", "--realizations", "2"]) == 2
    assert "--exposure = 30.0 is invalid: expected at most 24 hours a day" in capsys.readouterr().err
