"""``predyn people``: the shipped published values and curves, the comparison where the answer is
known (a fake run against curves made from itself), a partial curves table, the figure and CSV,
and bad input."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from fakerun import fake_run
from predyn.cli import main
from predyn.errors import InputError
from predyn.references import CURVES_FILE, QUANTITIES, RIENER_FILE, read_curves, read_peaks
from predyn.results.people import compare_run, measure, run_curves
from predyn.results.run import read_run
from predyn.tables import table_text


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return read_run(fake_run(tmp_path_factory.mktemp("people") / "run"))


def curves_file(path, run, shift: float = 0.0, sd: float = 2.0):
    """A curves table of every quantity: the run's own curves + ``shift`` at its own samples
    (every 5 % of the cycle)."""
    cycle, values = run_curves(run)
    columns = [cycle]
    header = ["cycle_pct"]
    for quantity in QUANTITIES:
        columns += [values[quantity] + shift, np.full(cycle.size, sd)]
        header += [f"{quantity}_mean", f"{quantity}_sd"]
    path.write_text(table_text(header, np.column_stack(columns)))
    return path


def by(rows, quantity, measure):
    (row,) = [r for r in rows if r.quantity == quantity and r.measure == measure]
    return row


def test_published_values_load_with_their_sources():
    peaks = read_peaks()
    assert {p.quantity for p in peaks} <= set(QUANTITIES)
    assert all(math.isnan(p.sd) or p.sd >= 0 for p in peaks) and all(p.source for p in peaks)
    costigan = [p for p in peaks if p.source.startswith("Costigan")]
    assert [(p.quantity, p.measure, p.mean, p.sd, p.n) for p in costigan] == [
        ("knee_extensor_moment", "max_stance", 1.16, 0.24, 35)]
    (strike,) = [p for p in peaks if (p.quantity, p.measure) == ("knee_flexion", "at_strike")]
    assert strike.mean == pytest.approx(read_curves(RIENER_FILE).mean["knee_flexion"][0], abs=0.05)  # its figure's


def test_shipped_curves_load_and_cite_their_source():
    curves = read_curves(CURVES_FILE)
    assert set(curves.mean) == set(QUANTITIES)
    np.testing.assert_array_equal(curves.cycle, np.arange(0, 101, 2))
    assert all(np.all(np.isfinite(curves.mean[q])) and np.all(curves.sd[q] >= 0) for q in QUANTITIES)
    assert all(np.all(curves.sd[q] > 0) for q in QUANTITIES if q.endswith(("flexion", "dorsiflexion")))
    comments = [line for line in CURVES_FILE.read_text().splitlines() if line.startswith("#")]
    assert any("Bovi" in line for line in comments) and any("10.1016/j.gaitpost.2010.08.009" in line
                                                            for line in comments)


def test_shipped_curves_agree_with_the_other_shipped_sources():
    """Bovi et al.'s adults against the published values shipped beside them (Riener et al.'s
    knee at strike, Costigan et al.'s peak knee extensor moment): each within the other's SD."""
    curves = read_curves(CURVES_FILE)
    peaks = {(p.quantity, p.measure, p.source.split()[0].rstrip(",")): p for p in read_peaks()}
    knee, knee_sd = curves.mean["knee_flexion"], curves.sd["knee_flexion"]
    riener = peaks["knee_flexion", "at_strike", "Riener"]
    assert abs(knee[0] - riener.mean) < knee_sd[0]
    costigan = peaks["knee_extensor_moment", "max_stance", "Costigan"]
    stance = curves.cycle < 50  # the extensor peak comes in the first half of stance
    extensor = curves.mean["knee_extensor_moment"]
    assert abs(np.max(extensor[stance]) - costigan.mean) < costigan.sd


def test_shipped_curves_have_the_shape_of_stepping_up():
    """What the table itself says, read as a stride: the knee strikes flexed, straightens in stance
    and flexes again in swing; the hip is most flexed at strike and extends through stance; the
    ankle dorsiflexes in early stance and plantarflexes at push-off, under its moment's peak."""
    curves = read_curves(CURVES_FILE)
    cycle, mean, sd = curves.cycle, curves.mean, curves.sd
    knee = mean["knee_flexion"]
    least = int(np.argmin(knee))
    swing_peak = int(least + np.argmax(knee[least:]))
    assert knee[0] - knee[least] > 2 * sd["knee_flexion"][least]
    assert knee[swing_peak] - knee[least] > 2 * sd["knee_flexion"][swing_peak]
    assert cycle[least] < cycle[swing_peak] < 100
    hip = mean["hip_flexion"]
    assert np.argmax(hip) == 0 and cycle[np.argmin(hip)] > cycle[least]
    ankle = mean["ankle_dorsiflexion"]
    dorsi, plantar = int(np.argmax(ankle)), int(np.argmin(ankle))
    assert dorsi < plantar and ankle[dorsi] > 0 > ankle[plantar]
    assert np.argmax(mean["ankle_plantarflexor_moment"]) < plantar


def test_shipped_curves_frontal_and_transverse_planes_of_the_stance():
    """Bovi et al.'s stance hip, read in the table's signs: the hip adducts in early stance, under
    an abductor moment that carries the single support and is gone in swing; the pelvis turns
    little (a few degrees each way) — the ranges predyn's runs are measured against."""
    curves = read_curves(CURVES_FILE)
    cycle, mean = curves.cycle, curves.mean
    early = cycle <= 30
    assert np.max(mean["hip_adduction"][early]) > 5.0 > np.max(mean["hip_adduction"][cycle >= 50])
    single = (cycle >= 14) & (cycle <= 50)
    assert np.min(mean["hip_abductor_moment"][single]) > 0.3
    assert np.max(np.abs(mean["hip_abductor_moment"][cycle >= 80])) < 0.1
    assert np.max(np.abs(mean["pelvis_rotation"])) < 6.0


def test_shipped_curves_powers_of_stepping_up():
    """Bovi et al.'s sagittal joint powers read as a step-up: the knee generates most of the energy
    early in stance (its extensors lifting the body onto the step), the ankle at the push-off late
    in stance, the hip less than either; each power is the moment times a velocity, so it is small
    where the joint hardly moves (the knee's in the swing is within ±0.5 W/kg)."""
    curves = read_curves(CURVES_FILE)
    cycle, mean = curves.cycle, curves.mean
    knee, ankle, hip = mean["knee_power"], mean["ankle_power"], mean["hip_power"]
    assert 10 <= cycle[np.argmax(knee)] <= 30 and np.max(knee) > 1.5
    assert 50 <= cycle[np.argmax(ankle)] <= 70 and np.max(ankle) > 1.0
    assert np.max(hip) < min(np.max(knee), np.max(ankle))
    assert np.max(np.abs(knee[cycle >= 75])) < 0.5


def test_riener_curves_climb_step_over_step():
    """Riener et al.'s means read as step-over-step climbing, where Bovi et al.'s step-up does not
    climb: the swinging knee flexes past its strike angle (to clear the next step) and the cycle
    closes (the strike's angles again at 100 %); its stance agrees with the other shipped sources —
    the knee extensor's stance peak within Costigan et al.'s SD, the knee at strike and the
    ankle's push-off peak within Bovi et al.'s SD."""
    riener, bovi = read_curves(RIENER_FILE), read_curves(CURVES_FILE)
    assert set(riener.mean) == {"hip_flexion", "knee_flexion", "ankle_dorsiflexion", "hip_extensor_moment",
                                "knee_extensor_moment", "ankle_plantarflexor_moment"}
    assert all(np.all(np.isnan(riener.sd[q])) for q in riener.mean)  # means only
    cycle, knee = riener.cycle, riener.mean["knee_flexion"]
    least = int(np.argmin(knee))
    assert 40 <= cycle[least] <= 60 and np.max(knee[least:]) > knee[0] + 15
    for q in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion"):
        assert abs(riener.mean[q][-1] - riener.mean[q][0]) < 1.5, q
    costigan = [p for p in read_peaks() if p.source.startswith("Costigan")][0]
    extensor = riener.mean["knee_extensor_moment"][cycle < 50]
    assert abs(np.max(extensor) - costigan.mean) < costigan.sd
    assert abs(knee[0] - bovi.mean["knee_flexion"][0]) < bovi.sd["knee_flexion"][0]
    for table in (riener, bovi):  # the push-off: the plantarflexor moment's peak before the least ankle angle
        assert np.argmax(table.mean["ankle_plantarflexor_moment"]) < np.argmin(table.mean["ankle_dorsiflexion"])
    peak = np.argmax(bovi.mean["ankle_plantarflexor_moment"])
    assert abs(np.max(riener.mean["ankle_plantarflexor_moment"]) - bovi.mean["ankle_plantarflexor_moment"][peak]) \
        < bovi.sd["ankle_plantarflexor_moment"][peak]
    comments = [line for line in RIENER_FILE.read_text().splitlines() if line.startswith("#")]
    assert any("Riener" in line for line in comments) and any("10.1016/s0966-6362(01)00162-x" in line
                                                              for line in comments)


def test_a_reference_of_means_only_fits_without_its_share_outside(run, tmp_path, capsys):
    """A curves table without SD (a curve read off a figure): r and RMS as with one, the share
    outside mean ± SD left empty in people.csv, and the figure drawn."""
    cycle, values = run_curves(run)
    path = tmp_path / "means.csv"
    path.write_text(table_text(["cycle_pct", "knee_flexion_mean"], np.column_stack([cycle, values["knee_flexion"] + 4.0])))
    rows = compare_run(run, [], [read_curves(path)])
    assert by(rows, "knee_flexion", "rms").value == pytest.approx(4.0)
    assert by(rows, "knee_flexion", "r").value == pytest.approx(1.0)
    assert math.isnan(by(rows, "knee_flexion", "outside_sd_pct").value)
    out = tmp_path / "people"
    assert main(["people", str(run.path), "--curves", str(path), "--out", str(out)]) == 0
    assert "nan" not in capsys.readouterr().out  # the terminal's table leaves the cell empty, as people.csv does
    outside = [r for r in csv.DictReader(open(out / "people.csv")) if r["measure"] == "outside_sd_pct"]
    assert [r["value"] for r in outside] == [""]
    assert (out / "people.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_powers_are_net_moment_times_velocity(tmp_path):
    """hip, knee and ankle power: (τ + τ_passive) q̇ / m of the flexion / dorsiflexion DOF, in W/kg."""
    path = fake_run(tmp_path / "run")
    (path / "passive_torques.csv").write_text((path / "torques.csv").read_text())
    run = read_run(path)
    _, values = run_curves(run)
    for quantity, dof in (("hip_power", "hip_flexion_l"), ("knee_power", "knee_flexion_l"),
                          ("ankle_power", "ankle_dorsiflexion_l")):
        net = 2 * run.column(run.torques, dof)
        np.testing.assert_allclose(values[quantity], net * run.column(run.velocities, dof) / run.body_mass)
    assert not np.allclose(values["knee_power"], 0.0)


def test_frontal_and_transverse_quantities_read_their_own_dofs(run):
    """hip adduction and pelvis rotation are the DOFs' angles in degrees, the abductor moment minus the
    adduction DOF's torque over the body mass (an internal abductor moment balances an adducting load)."""
    _, values = run_curves(run)
    np.testing.assert_allclose(values["hip_adduction"], np.degrees(run.column(run.motion, "hip_adduction_l")))
    np.testing.assert_allclose(values["pelvis_rotation"], np.degrees(run.column(run.motion, "pelvis_rz")))
    np.testing.assert_allclose(values["hip_abductor_moment"],
                               -run.column(run.torques, "hip_adduction_l") / run.body_mass)
    assert not np.allclose(values["hip_abductor_moment"], values["hip_extensor_moment"])


def test_a_partial_curves_table_measures_what_it_has(run, tmp_path):
    cycle, values = run_curves(run)
    path = tmp_path / "knee.csv"
    path.write_text(table_text(["cycle_pct", "knee_flexion_mean", "knee_flexion_sd"],
                               np.column_stack([cycle, values["knee_flexion"] + 3.0, np.full(cycle.size, 1.0)])))
    rows = compare_run(run, [], [read_curves(path)])
    assert by(rows, "knee_flexion", "rms").value == pytest.approx(3.0)
    hip = {r.measure for r in rows if r.quantity == "hip_flexion"}
    assert hip == {"min", "max"}
    assert by(rows, "hip_flexion", "max").value == pytest.approx(measure(cycle, values["hip_flexion"], "max", 100))


def test_a_run_equal_to_the_mean_fits_exactly(run, tmp_path):
    rows = compare_run(run, [], [read_curves(curves_file(tmp_path / "c.csv", run))])
    for quantity in QUANTITIES:
        assert by(rows, quantity, "r").value == pytest.approx(1.0)
        assert by(rows, quantity, "rms").value == pytest.approx(0.0, abs=1e-12)
        assert by(rows, quantity, "r_stance").value == pytest.approx(1.0)
        assert by(rows, quantity, "rms_stance").value == pytest.approx(0.0, abs=1e-12)
        assert by(rows, quantity, "outside_sd_pct").value == 0.0
        low = by(rows, quantity, "min")
        assert low.value == pytest.approx(low.people)


@pytest.mark.parametrize(("sd", "outside"), [(2.0, 100.0), (10.0, 0.0)])
def test_a_shifted_run_differs_by_the_shift(run, tmp_path, sd, outside):
    rows = compare_run(run, [], [read_curves(curves_file(tmp_path / "c.csv", run, shift=5.0, sd=sd))])
    knee = by(rows, "knee_flexion", "rms")
    assert knee.value == pytest.approx(5.0) and knee.unit == "deg"
    assert by(rows, "knee_flexion", "rms_stance").value == pytest.approx(5.0)
    assert by(rows, "knee_flexion", "r").value == pytest.approx(1.0)
    assert by(rows, "knee_flexion", "outside_sd_pct").value == outside
    assert by(rows, "knee_flexion", "max").people - by(rows, "knee_flexion", "max").value == pytest.approx(5.0)
    least = by(rows, "knee_flexion", "min_stance")
    assert least.people - least.value == pytest.approx(5.0)


def test_stance_measures_see_only_the_stance(run, tmp_path):
    """A reference equal to the run up to its lift-off and 10 deg off after it: the stance fit is
    exact, the whole cycle's is not."""
    cycle, values = run_curves(run)
    lift_off = 100 * (0.5 + 0.15) / 1.0  # T + t_ds over 2T, the fake run's
    knee = values["knee_flexion"] + np.where(cycle > lift_off + 1e-9, 10.0, 0.0)
    path = tmp_path / "knee.csv"
    path.write_text(table_text(["cycle_pct", "knee_flexion_mean", "knee_flexion_sd"],
                               np.column_stack([cycle, knee, np.full(cycle.size, 1.0)])))
    rows = compare_run(run, [], [read_curves(path)])
    assert by(rows, "knee_flexion", "rms_stance").value == pytest.approx(0.0, abs=1e-12)
    assert by(rows, "knee_flexion", "r_stance").value == pytest.approx(1.0)
    assert by(rows, "knee_flexion", "rms").value > 1.0


def test_published_values_beside_the_run(run):
    cycle, values = run_curves(run)
    stance = cycle <= 100 * (0.5 + 0.15) / 1.0 + 1e-9  # T + t_ds over 2T
    rows = compare_run(run, read_peaks())
    costigan = [r for r in rows if r.source.startswith("Costigan")][0]
    assert (costigan.people, costigan.people_sd) == (1.16, 0.24)
    assert costigan.value == pytest.approx(np.max(values["knee_extensor_moment"][stance]))
    strike = by(rows, "knee_flexion", "at_strike")
    assert strike.value == pytest.approx(np.degrees(run.column(run.motion, "knee_flexion_l")[0]))


def test_moments_are_net_of_passive_torques(tmp_path):
    path = fake_run(tmp_path / "run")
    (path / "passive_torques.csv").write_text((path / "torques.csv").read_text())
    _, active = run_curves(read_run(fake_run(tmp_path / "active")))
    _, net = run_curves(read_run(path))
    np.testing.assert_allclose(net["knee_extensor_moment"], 2 * active["knee_extensor_moment"])
    col = read_run(path).dof_names.index("knee_flexion_l")
    tau = np.loadtxt(path / "torques.csv", delimiter=",", skiprows=1)[:, col + 1]
    np.testing.assert_allclose(active["knee_extensor_moment"], -tau / read_run(path).body_mass)


def test_cli_writes_table_csv_and_figure(run, tmp_path, capsys):
    other = fake_run(tmp_path / "heavier", scale=1.2)
    out = tmp_path / "people"
    curves = curves_file(tmp_path / "c.csv", run)
    assert main(["people", str(run.path), str(other), "--curves", str(curves), "--out", str(out), "--in-runs"]) == 0
    said = capsys.readouterr().out
    assert "knee_extensor_moment" in said and "Costigan" in said
    rows = list(csv.DictReader(open(out / "people.csv")))
    assert {r["run"] for r in rows} == {"run", "heavier"}
    knee_r = [r for r in rows if (r["run"], r["quantity"], r["measure"]) == ("run", "knee_flexion", "r")]
    assert float(knee_r[0]["value"]) == pytest.approx(1.0)
    assert (out / "people.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    own = list(csv.DictReader(open(other / "people.csv")))
    assert {r["run"] for r in own} == {"heavier"}


def test_cli_curves_alone_takes_the_shipped_table(run, tmp_path, capsys):
    out = tmp_path / "people"
    assert main(["people", str(run.path), "--curves", "--out", str(out)]) == 0
    rows = list(csv.DictReader(open(out / "people.csv")))
    fitted = {r["quantity"] for r in rows if r["measure"] == "r"}
    assert fitted == set(QUANTITIES) and {r["source"] for r in rows if r["measure"] == "r"} == {CURVES_FILE.name}
    assert main(["people", str(run.path), "--curves", "riener", "--out", str(tmp_path / "riener")]) == 0
    named = {r["source"] for r in csv.DictReader(open(tmp_path / "riener" / "people.csv")) if r["measure"] == "r"}
    assert named == {RIENER_FILE.name}
    assert main(["people", str(run.path), "--out", str(tmp_path / "bare")]) == 0
    bare = list(csv.DictReader(open(tmp_path / "bare" / "people.csv")))
    assert not [r for r in bare if r["measure"] == "r"]
    capsys.readouterr()


def test_several_references_measure_the_run_against_each(run, tmp_path, capsys):
    """Two tables in one call: each quantity's fit against each, its rows named after its table;
    the knee's least stance flexion beside each; a quantity only one table holds is fitted once."""
    cycle, values = run_curves(run)
    knee_only = tmp_path / "knee_only.csv"
    knee_only.write_text(table_text(["cycle_pct", "knee_flexion_mean"],
                                    np.column_stack([cycle, values["knee_flexion"] + 4.0])))
    full = curves_file(tmp_path / "full.csv", run, shift=1.0)
    rows = compare_run(run, [], [read_curves(knee_only), read_curves(full)])
    rms = {r.source: r.value for r in rows if (r.quantity, r.measure) == ("knee_flexion", "rms")}
    assert rms == pytest.approx({"knee_only.csv": 4.0, "full.csv": 1.0})
    least = {r.source: r.people - r.value for r in rows if (r.quantity, r.measure) == ("knee_flexion", "min_stance")}
    assert least == pytest.approx({"knee_only.csv": 4.0, "full.csv": 1.0})
    assert [r.source for r in rows if (r.quantity, r.measure) == ("hip_flexion", "rms")] == ["full.csv"]
    out = tmp_path / "people"
    assert main(["people", str(run.path), "--curves", str(knee_only), "--curves", "--out", str(out)]) == 0
    fitted = {(r["quantity"], r["source"]) for r in csv.DictReader(open(out / "people.csv")) if r["measure"] == "r"}
    assert fitted == {("knee_flexion", "knee_only.csv")} | {(q, CURVES_FILE.name) for q in QUANTITIES}
    assert (out / "people.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["people", str(run.path), "--curves", "riener", "--curves", "riener",
                 "--out", str(tmp_path / "twice")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "given twice" in err[0] and RIENER_FILE.name in err[0]
    assert not (tmp_path / "twice").exists()


def test_cli_refuses_a_folder_that_is_not_a_run(run, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    out = tmp_path / "people"
    assert main(["people", str(run.path), str(tmp_path / "empty"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a predyn run directory" in err[0]
    assert not out.exists()


def test_cli_refuses_a_run_missing_a_column(tmp_path, capsys):
    path = fake_run(tmp_path / "run")
    header, *rows = (path / "torques.csv").read_text().splitlines()
    drop = header.split(",").index("knee_flexion_l")
    (path / "torques.csv").write_text("\n".join(",".join(c for k, c in enumerate(line.split(",")) if k != drop)
                                                for line in [header, *rows]) + "\n")
    out = tmp_path / "people"
    assert main(["people", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "torques.csv" in err[0] and "knee_flexion_l" in err[0]
    assert not out.exists()


def test_cli_marks_a_failed_run(tmp_path, capsys):
    path = fake_run(tmp_path / "broken", failed=True)
    assert main(["people", str(path), "--out", str(tmp_path / "people")]) == 0
    assert "broken: FAILED: solver status: Maximum_Iterations_Exceeded" in capsys.readouterr().out


@pytest.mark.parametrize(("text", "says"), [
    ("cycle_pct,knee_flexion_sd\n0,1\n100,2\n", "has no 'knee_flexion_mean'"),
    ("cycle_pct,knee_flexion_mean,knee_flexion_sd\n0,1,-1\n100,2,1\n", "cannot be negative"),
    ("cycle_pct,knee_flexion_mean,knee_flexion_sd\n0,1,1\n90,2,1\n", "from 0 to 100"),
    ("cycle_pct,elbow_mean,elbow_sd\n0,1,1\n100,2,1\n", "unknown column 'elbow_mean'"),
    ("cycle_pct,knee_flexion_mean,knee_flexion_sd\n0,1,x\n100,2,1\n", "'x' is not a number"),
])
def test_cli_refuses_a_bad_curves_table(run, tmp_path, capsys, text, says):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    out = tmp_path / "people"
    assert main(["people", str(run.path), "--curves", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and says in err[0]
    assert not out.exists()


def test_a_bad_published_table_names_its_row(tmp_path):
    bad = tmp_path / "peaks.csv"
    bad.write_text("quantity,measure,mean,sd,n,unit,source\nknee_flexion,at_strike,60,,10,rad,someone 2000\n")
    with pytest.raises(InputError, match="data row 1: unit 'rad'"):
        read_peaks(bad)
