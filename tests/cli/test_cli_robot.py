"""``--robot FILE`` on every command: the shipped ATHLETE file gives the default's numbers, a
quadruped's log is read and estimated with the quadruped's joints and legs (forces against the
spring-mass truth), the robot is recorded in every output, and the bad inputs of issue 19
(a log whose joint names match none or only some of the robot's, a springs file for another
leg count, a report for another robot, a bad robot file) are one line with nothing written."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline.fileio.errors import SpringsLegCountError
from pipeline.fileio.springs_file import read_springs_file, springs_file_text
from pipeline.robot.identity import robot_identity
from pipeline.robot.model import (
    GRAVITY_WORLD_M_S2,
    Robot,
    default_robot,
    default_robot_file,
    load_robot_file,
)
from pipeline.statics.springs import Springs
from tests.cli._standing import StandingTruth, write_standing_log
from tests.cli.conftest import Run

ATHLETE_FILE = default_robot_file()
QUAD_FILE = ATHLETE_FILE.with_name("quadruped.toml")


@pytest.fixture(scope="module")
def quad() -> Robot:
    return load_robot_file(QUAD_FILE)


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory, quad: Robot) -> dict[str, object]:
    """Standing logs with their truth: ATHLETE's, the quadruped's, the quadruped's under
    lower-case names, and one lacking the quadruped's last leg."""
    d = tmp_path_factory.mktemp("robot_logs")
    out: dict[str, object] = {"dir": d}
    out["athlete_truth"] = write_standing_log(default_robot(), d / "athlete.mcap", seconds=2.0)
    out["quad_truth"] = write_standing_log(quad, d / "quad.mcap")
    names = tuple(n.lower() for n in quad.joint_names)
    write_standing_log(quad, d / "quad_lower.mcap", names=names)
    write_standing_log(quad, d / "quad_3legs.mcap", n_logged=9)  # LF, RF, LH joints only
    return out


def _robot_file(path: Path, *, log_names: dict[str, str] | None = None) -> Path:
    """A copy of the shipped quadruped's robot file at ``path`` (its URDF named by absolute
    path) with a ``[log_names]`` table."""
    text = QUAD_FILE.read_text(encoding="utf-8")
    urdf = QUAD_FILE.with_name("quadruped.urdf")
    text = text.replace('urdf = "quadruped.urdf"', f'urdf = "{urdf}"')
    if log_names:
        text += "\n[log_names]\n" + "".join(f'{k} = "{v}"\n' for k, v in log_names.items())
    path.write_text(text, encoding="utf-8")
    return path


def _estimate(run: Run, log: Path, out: Path, *extra: object) -> tuple[int, list[str]]:
    return run("estimate", log, "-o", out, "--window-s", "30", *extra)


def test_shipped_athlete_file_gives_the_default_numbers(run: Run, tmp_path: Path,
                                                         logs: dict[str, object]) -> None:
    log = Path(str(logs["dir"])) / "athlete.mcap"
    assert _estimate(run, log, tmp_path / "a")[0] == 0
    assert _estimate(run, log, tmp_path / "b", "--robot", ATHLETE_FILE)[0] == 0
    with np.load(tmp_path / "a" / "estimate.npz") as a, \
            np.load(tmp_path / "b" / "estimate.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
        forces = a["forces"]
    truth = logs["athlete_truth"]
    assert isinstance(truth, StandingTruth)
    np.testing.assert_allclose(forces[:, :, 2].sum(axis=1), truth.weight_n, rtol=1e-9)  # sum F = W
    ja = json.loads((tmp_path / "a" / "estimate.json").read_text())
    jb = json.loads((tmp_path / "b" / "estimate.json").read_text())
    assert ja["robot"] == jb["robot"] == robot_identity(default_robot())
    for d in ("p", "q"):
        extra = ("--robot", ATHLETE_FILE) if d == "q" else ()
        rc, _ = run("predict", "-o", tmp_path / d, "--distance", "1", "--approaches",
                    "reference,sway", "--no-plots", "--no-tolerances", "--workers", "1",
                    "--payload", "0", *extra)
        assert rc == 0
    pa = json.loads((tmp_path / "p" / "prediction.json").read_text())
    pb = json.loads((tmp_path / "q" / "prediction.json").read_text())
    for doc in (pa, pb):
        doc.pop("timings_s")
        for a in doc["approaches"].values():
            a.pop("wall_s", None)
            for s in a.get("steps", []):
                s.pop("wall_s", None)
    assert pa == pb and pa["robot"]["name"] == "ATHLETE" and pa["robot"]["n_legs"] == 6


def test_quadruped_log_estimated_with_its_legs(run: Run, tmp_path: Path, quad: Robot,
                                               logs: dict[str, object]) -> None:
    """Forces of the 4-leg standing log against the spring-mass truth (within 0.5 % of W/4),
    sum F = W, torques within 1 point of tau_max; the per-leg tables have legs 1..4."""
    d = Path(str(logs["dir"]))
    rc, err = _estimate(run, d / "quad.mcap", tmp_path / "q", "--robot", QUAD_FILE)
    assert rc == 0, err
    truth = logs["quad_truth"]
    assert isinstance(truth, StandingTruth)
    with np.load(tmp_path / "q" / "estimate.npz") as z:
        forces, ratio, names = z["forces"], z["tau_ratio"], [str(n) for n in z["joint_names"]]
    assert forces.shape[1:] == (4, 3) and names == list(quad.joint_names)
    rms = np.sqrt(np.mean((forces - truth.forces_world_n) ** 2))
    assert rms < 0.005 * truth.weight_n / 4
    np.testing.assert_allclose(forces[:, :, 2].sum(axis=1), truth.weight_n, rtol=1e-9)
    want = np.abs(truth.tau_nm) / quad.tau_max_nm
    assert np.max(np.abs(ratio - want)) < 0.01
    meta = json.loads((tmp_path / "q" / "estimate.json").read_text())
    assert meta["robot"]["name"] == "swaylab quadruped" and meta["robot"]["n_legs"] == 4
    assert meta["robot"]["leg_names"] == ["LF", "RF", "LH", "RH"]
    assert meta["springs_source"] == "default 5.099 kgf/mm"  # the robot file's [defaults] k_zz
    np.testing.assert_allclose(meta["springs"]["k_zz"], [5e4] * 4)
    legs = [line.split(",")[0] for line in
            (tmp_path / "q" / "footfalls.csv").read_text().splitlines()[1:]]
    assert sorted(legs) == ["1", "2", "3", "4"]
    import pandas as pd

    columns = set(pd.read_parquet(tmp_path / "q" / "estimate.parquet").columns)
    assert {"f4_z", "lift_4", "tau__RH_KFE"} <= columns and "f5_z" not in columns


def test_pose_of_any_robot_and_payload(run: Run, capsys: pytest.CaptureFixture[str],
                                       quad: Robot) -> None:
    """pose --robot: the robot's [stand] on its default springs, the payload added to it
    (sum of f_z = (m + payload) g); the shipped file prints ATHLETE's table unchanged."""
    from pipeline.cli.main import main

    def pose(*argv: object) -> dict[str, object]:
        assert main(["pose", "--json", *map(str, argv)]) == 0
        return dict(json.loads(capsys.readouterr().out))

    doc = pose("--robot", QUAD_FILE, "--payload", "10")
    fz = sum(f[2] for f in doc["forces_world_n"])  # type: ignore[union-attr]
    assert doc["robot"] == "swaylab quadruped" and len(doc["forces_world_n"]) == 4  # type: ignore[arg-type]
    assert abs(fz - (quad.total_mass_kg + 10.0) * -GRAVITY_WORLD_M_S2[2]) < 0.01
    assert pose("--robot", ATHLETE_FILE) == pose()


def test_ingest_takes_the_robots_joint_order(run: Run, tmp_path: Path, quad: Robot,
                                            logs: dict[str, object]) -> None:
    d = Path(str(logs["dir"]))
    assert run("ingest", d / "quad.mcap", "-o", tmp_path / "q.npz", "--robot", QUAD_FILE)[0] == 0
    with np.load(tmp_path / "q.npz") as z:
        assert z["q"].shape[1] == 12
        np.testing.assert_allclose(z["q"], np.broadcast_to(quad.stand_q_rad, z["q"].shape),
                                   atol=1e-4)


def test_log_names_map_a_log_and_the_command_line_wins(run: Run, tmp_path: Path, quad: Robot,
                                                        logs: dict[str, object]) -> None:
    d = Path(str(logs["dir"]))
    lower = d / "quad_lower.mcap"
    rc, err = run("ingest", lower, "-o", tmp_path / "x.npz", "--robot", QUAD_FILE)
    assert rc == 1 and len(err) == 1 and not (tmp_path / "x.npz").exists()
    line = err[0]
    assert str(lower) in line and "/joint_states" in line and "lf_haa" in line
    assert str(QUAD_FILE) in line and "[log_names]" in line and "--joint-names" in line
    names = {n.lower(): n for n in quad.joint_names}
    robot = _robot_file(tmp_path / "named.toml", log_names=names)
    assert run("ingest", lower, "-o", tmp_path / "y.npz", "--robot", robot)[0] == 0
    with np.load(tmp_path / "y.npz") as z:
        np.testing.assert_allclose(z["q"][0], quad.stand_q_rad, atol=1e-4)
    # --joint-names beats [log_names]: lf_haa read as LF_HFE and lf_hfe as LF_HAA
    swap = "lf_haa=LF_HFE,lf_hfe=LF_HAA"
    assert run("ingest", lower, "-o", tmp_path / "z.npz", "--robot", robot,
               "--joint-names", swap)[0] == 0
    with np.load(tmp_path / "z.npz") as z, np.load(tmp_path / "y.npz") as y:
        np.testing.assert_array_equal(z["q"][:, 0], y["q"][:, 1])
        np.testing.assert_array_equal(z["q"][:, 1], y["q"][:, 0])
        np.testing.assert_array_equal(z["q"][:, 2:], y["q"][:, 2:])


def test_log_with_some_of_the_robots_joints(run: Run, tmp_path: Path,
                                            logs: dict[str, object]) -> None:
    d = Path(str(logs["dir"]))
    rc, err = _estimate(run, d / "quad_3legs.mcap", tmp_path / "e", "--robot", QUAD_FILE)
    assert rc == 1 and len(err) == 1 and not (tmp_path / "e").exists()
    assert "RH_HAA" in err[0] and "3 of the 12 joint(s)" in err[0] and str(QUAD_FILE) in err[0]


def test_springs_file_for_another_leg_count(run: Run, tmp_path: Path, quad: Robot,
                                            logs: dict[str, object]) -> None:
    athlete = default_robot()
    six = tmp_path / "six.toml"
    six.write_text(springs_file_text(Springs.uniform(6, 4e4), robot=athlete))
    for fit in (True, False):  # with its [fit.robot] record, and a bare file of six [legN]
        if not fit:
            six.write_text(springs_file_text(Springs.uniform(6, 4e4)))
        rc, err = _estimate(run, Path(str(logs["dir"])) / "quad.mcap", tmp_path / "e",
                            "--robot", QUAD_FILE, "--springs", six)
        assert rc == 1 and len(err) == 1 and not (tmp_path / "e").exists()
        assert str(six) in err[0] and "6 legs" in err[0] and "has 4" in err[0]
    with pytest.raises(SpringsLegCountError):
        read_springs_file(six, quad.n_legs, robot=quad)
    # another robot of the same leg count: read, with a warning naming it
    other = tmp_path / "other.toml"
    text = springs_file_text(Springs.uniform(4, 5e4), robot=quad)
    other.write_text(text.replace('name = "swaylab quadruped"', 'name = "ANYmal C"'))
    sf = read_springs_file(other, 4, robot=quad)
    assert len(sf.warnings) == 1 and "ANYmal C" in sf.warnings[0]
    rc, _ = _estimate(run, Path(str(logs["dir"])) / "quad.mcap", tmp_path / "f", "--robot",
                      QUAD_FILE, "--springs", other)
    assert rc == 0


def test_calibration_records_the_robot_in_the_springs_file(run: Run, tmp_path: Path,
                                                           quad: Robot) -> None:
    cal = Path(__file__).resolve().parents[2] / "sample_logs" / "calibration.mcap"
    assert run("calibrate", cal, "-o", tmp_path / "s.toml")[0] == 0
    doc = tomllib.loads((tmp_path / "s.toml").read_text())
    rec = doc["fit"]["robot"]
    athlete = robot_identity(default_robot())
    assert rec["name"] == "ATHLETE" and rec["n_legs"] == 6
    assert rec["urdf_sha256"] == athlete["urdf_sha256"]
    with pytest.raises(SpringsLegCountError, match=r"for 6 legs \(made for ATHLETE\)"):
        read_springs_file(tmp_path / "s.toml", 4, robot=quad)


def _bad_robot(tmp_path: Path) -> Path:
    """The shipped quadruped's robot file with a leg joint the URDF lacks."""
    bad = _robot_file(tmp_path / "bad_robot.toml")
    text = bad.read_text().replace('"LF_KFE"]', '"NO_SUCH_JOINT"]')
    bad.write_text(text)
    return bad


COMMANDS = {
    "ingest": ("ingest", "{log}", "-o", "{out}.npz"),
    "inspect": ("inspect", "{log}"),
    "estimate": ("estimate", "{log}", "-o", "{out}"),
    "calibrate": ("calibrate", "{log}", "-o", "{out}.toml"),
    "predict": ("predict", "-o", "{out}"),
    "simulate": ("simulate", "-o", "{out}.mcap"),
    "run": ("run", "--reference", "{log}", "-o", "{out}"),
    "batch": ("batch", "{log}", "-o", "{out}"),
    "export": ("export", "{log}", "-o", "{out}.mcap"),
    "pose": ("pose",),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_bad_robot_file_is_one_line_and_writes_nothing(run: Run, tmp_path: Path,
                                                       logs: dict[str, object],
                                                       command: str) -> None:
    bad = _bad_robot(tmp_path)
    log = Path(str(logs["dir"])) / "athlete.mcap"
    out = tmp_path / "out"
    argv = [a.format(log=log, out=out) for a in COMMANDS[command]]
    before = sorted(p.name for p in tmp_path.iterdir())
    rc, err = run(*argv, "--robot", bad)
    assert rc != 0 and len(err) == 1, err
    assert str(bad) in err[0] and "NO_SUCH_JOINT" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_report_header_names_the_shipped_robot() -> None:
    from reports.html import render_html
    from tests.reports._docs import make_doc

    html = render_html(make_doc())
    assert "Robot <b>athlete</b> (6 legs, 36 joints" in html and "the shipped model" in html
    assert "robot file" not in html


def test_version_2_results_read_as_athlete(tmp_path: Path) -> None:
    from reports.errors import ResultsFileError
    from reports.schema import SCHEMA_VERSION, load_results, validate
    from tests.reports._docs import make_doc

    assert SCHEMA_VERSION == 3
    doc = make_doc()
    assert validate(doc)["robot"]["n_legs"] == 6
    v2 = {k: v for k, v in doc.items() if k != "robot"}
    v2["schema_version"] = 2
    (tmp_path / "results.json").write_text(json.dumps(v2))
    read = load_results(tmp_path)
    assert read["robot"] is None and read["run"] == doc["run"]
    from pipeline.robot.identity import same_robot

    assert same_robot(read["robot"], default_robot())
    assert not same_robot(read["robot"], load_robot_file(QUAD_FILE))
    del doc["robot"]
    with pytest.raises(ResultsFileError, match="robot is missing"):
        validate(doc)
    doc = make_doc()
    doc["robot"]["n_legs"] = 4
    with pytest.raises(ResultsFileError, match=r"robot\.n_legs is 4"):
        validate(doc)


def test_job_default_springs_are_the_robots(quad: Robot) -> None:
    """With neither springs nor a calibration, swaylab run's springs are the robot file's
    [defaults] k_zz, said in the source, and its springs.toml records the robot."""
    from pipeline.job.run import MainJob, RunInputs

    job = MainJob(RunInputs(robot=quad))
    springs, section, _cal, text = job.springs({})
    np.testing.assert_allclose(springs.k_zz_n_per_m, [5e4] * 4)
    assert section["source"].startswith("default 5.099 kgf/mm")
    assert text is not None and tomllib.loads(text)["fit"]["robot"]["n_legs"] == 4
    athlete = MainJob(RunInputs()).springs({})
    assert athlete[1]["source"].startswith("default 4 kgf/mm")


def test_batch_workers_load_the_robot_and_rows_record_it(run: Run, tmp_path: Path,
                                                         logs: dict[str, object]) -> None:
    import pandas as pd

    log = Path(str(logs["dir"])) / "quad.mcap"
    out = tmp_path / "b"
    rc, err = run("batch", log, "-o", out, "--robot", QUAD_FILE, "--workers", "1")
    assert rc == 0, err
    row = pd.read_csv(out / "results.csv").iloc[0]
    assert row["status"] == "ok" and row["robot"] == "swaylab quadruped"
    assert row["peak_joint"] in load_robot_file(QUAD_FILE).joint_names
    marker = json.loads((out / ".swaylab-output.json").read_text())
    assert marker["settings"]["robot"]["n_legs"] == 4
    rc, err = run("batch", log, "-o", out)  # the same directory for ATHLETE: refused at once
    assert rc == 1 and len(err) == 1 and "robot swaylab quadruped -> ATHLETE" in err[0]


def test_run_of_a_quadruped_records_it_everywhere(run: Run, tmp_path: Path,
                                                  logs: dict[str, object]) -> None:
    """swaylab run --robot: results.json's robot, the report's header, springs.toml's
    [fit.robot] and the robot file's default springs; swaylab report --robot checks it."""
    from reports.schema import load_results

    out = tmp_path / "r"
    rc, err = run("run", "--reference", Path(str(logs["dir"])) / "quad.mcap", "--robot",
                  QUAD_FILE, "-o", out)
    assert rc == 0, err
    doc = load_results(out)
    assert doc["schema_version"] == 3 and doc["robot"] == robot_identity(load_robot_file(QUAD_FILE))
    assert doc["springs"]["k_zz"] == [5e4] * 4 and "5.099 kgf/mm" in doc["springs"]["source"]
    html = (out / "report.html").read_text()
    assert "Robot <b>swaylab quadruped</b> (4 legs, 12 joints" in html
    assert "legs LF, RF, LH, RH" in html and "robot file quadruped.toml" in html
    springs = tomllib.loads((out / "springs.toml").read_text())
    assert springs["fit"]["robot"]["name"] == "swaylab quadruped"
    rc, err = run("report", out, "--robot", ATHLETE_FILE)
    assert rc == 1 and len(err) == 1 and "swaylab quadruped (4 legs" in err[0]
    assert str(ATHLETE_FILE) in err[0] and "ATHLETE" in err[0]
    bad = _bad_robot(tmp_path)
    rc, err = run("report", out, "--robot", bad)
    assert rc == 1 and len(err) == 1 and str(bad) in err[0]
    assert (out / "report.html").read_text() == html  # nothing replaced
    assert run("report", out, "--robot", QUAD_FILE)[0] == 0


def test_calibrate_reads_the_robot_files_default_rig(run: Run, tmp_path: Path) -> None:
    """Without --rig, calibrate reads [defaults] rig (relative to the robot file): a rig file
    with a bad corner is refused naming that file, and --rig still wins over it."""
    text = ATHLETE_FILE.read_text().replace(
        'urdf = "athlete.urdf"', f'urdf = "{ATHLETE_FILE.with_name("athlete.urdf")}"')
    robot = tmp_path / "athlete_rig.toml"
    robot.write_text(text.replace("[defaults]", '[defaults]\nrig = "site_rig.toml"'))
    (tmp_path / "site_rig.toml").write_text("[corners]\ncorner_1 = [1.0, 2.0]\n")
    cal = Path(__file__).resolve().parents[2] / "sample_logs" / "calibration.mcap"
    rc, err = run("calibrate", cal, "-o", tmp_path / "s.toml", "--robot", robot)
    assert rc == 1 and len(err) == 1 and "site_rig.toml" in err[0], err
    assert not (tmp_path / "s.toml").exists()
    good = tmp_path / "good_rig.toml"  # the simulator's corners (docs/formats.md)
    az = np.radians(30.0 + 60.0 * np.arange(6))
    good.write_text("[corners]\n" + "".join(
        f"corner_{k + 1} = [{1.375 * np.cos(a):.6f}, {1.375 * np.sin(a):.6f}, -0.30]\n"
        for k, a in enumerate(az)))
    rc, err = run("calibrate", cal, "-o", tmp_path / "s.toml", "--robot", robot, "--rig", good)
    assert rc == 0, err


def test_export_records_the_robot_and_its_legs(run: Run, tmp_path: Path,
                                               logs: dict[str, object]) -> None:
    from mcap.reader import make_reader

    out = tmp_path / "q.mcap"
    rc, err = run("export", Path(str(logs["dir"])) / "quad.mcap", "-o", out, "--robot", QUAD_FILE)
    assert rc == 0, err
    with out.open("rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        topics = {c.topic for c in reader.get_summary().channels.values()}  # type: ignore[union-attr]
    assert json.loads(meta["swaylab"]["robot"])["name"] == "swaylab quadruped"
    assert "/swaylab/contact_force/leg4" in topics and "/swaylab/contact_force/leg5" not in topics


def test_robot_log_names_lie_under_the_mapping(quad: Robot, tmp_path: Path) -> None:
    """[log_names] < the mapping file's [joint_names] < --joint-names, per robot joint; the
    mapping keeps naming the robot file for error messages; applying it twice changes nothing."""
    from dataclasses import replace

    from pipeline.ingest.mapping import TopicMapping, with_robot_log_names

    robot = replace(quad, log_names={"lf_haa": "LF_HAA", "lf_hfe": "LF_HFE"})
    site = tmp_path / "site.toml"
    site.write_text('[joint_names]\nhaa_of_lf = "LF_HAA"\n')
    mapping = with_robot_log_names(TopicMapping.from_toml(site), robot)
    log = dict(zip(quad.joint_names, mapping.log_joint_names(quad.joint_names), strict=True))
    assert log["LF_HAA"] == "haa_of_lf" and log["LF_HFE"] == "lf_hfe" and log["RH_KFE"] == "RH_KFE"
    assert with_robot_log_names(mapping, robot) == mapping
    assert mapping.robot_source == f"robot file {QUAD_FILE}"
