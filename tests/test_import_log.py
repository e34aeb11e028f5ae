"""Importing other simulators' logs: the Udacity preset, the CSV format, timing, bad input, refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agents import cli
from agents.imitation.demonstrations import load_episodes
from agents.scripted import LaneKeepingDriver
from hcs_gym.layout import DT_S
from hcs_gym.recording import DriverInfo, LogColumns, LogUnits, import_log, load, record, replay

LOCK = math.radians(25.0)
MPH = 0.44704
# steering, throttle, brake, speed (mph) of three Udacity samples 100 ms apart
UDACITY_VALUES = [(0.5, 0.2, 0.0, 10.0), (-1.0, 0.0, 0.5, 20.0), (0.0, -0.25, 0.0, 30.0)]
STAMPS = ["2017_03_18_20_57_53_209", "2017_03_18_20_57_53_309", "2017_03_18_20_57_53_409"]


def _udacity_log(path: Path, header: bool, directory: str) -> Path:
    lines = ["center,left,right,steering,throttle,brake,speed"] if header else []
    for stamp, (steer, throttle, brake, speed) in zip(STAMPS, UDACITY_VALUES, strict=True):
        images = [f"{directory}{side}_{stamp}.jpg" for side in ("center", "left", "right")]
        lines.append(", ".join([*images, f"{steer}", f"{throttle}", f"{brake}", f"{speed}"]))
    path.write_text("\n".join(lines) + "\n")
    return path


def _csv(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("header", "directory"),
    [
        (False, "C:\\Users\\driver\\Desktop\\run1\\IMG\\"),
        (True, "/home/driver/run1/IMG/"),
        (True, "IMG/"),
        (False, "IMG\\"),
    ],
)
def test_udacity_logs_import_with_the_simulators_units(tmp_path, header, directory):
    log = _udacity_log(tmp_path / "driving_log.csv", header, directory)
    imported = import_log(log, "udacity", out=tmp_path / "udacity-v0")
    assert imported.sample_period_s == pytest.approx(0.1)
    (episode,) = load(tmp_path / "udacity-v0")
    steer, throttle, brake, speed = np.array(UDACITY_VALUES).T
    # + steering turns right in the simulator, left in the env; negative throttle brakes
    expected_force = 4000.0 * np.maximum(throttle, 0) - 8000.0 * np.maximum(brake, -np.minimum(throttle, 0))
    np.testing.assert_allclose(episode.commands, np.column_stack([-steer * LOCK, expected_force])[:2])
    np.testing.assert_allclose(episode.infos["speed_mps"], speed * MPH)
    np.testing.assert_array_equal(episode.infos["log_row"], np.arange(3) + 1 + header)
    assert episode.sample_period_s == pytest.approx(0.1) and episode.n_steps == 2
    assert episode.states is None and episode.observations is None and episode.poses is None
    assert episode.rewards is None
    meta = episode.metadata
    assert meta.source == "imported:udacity" and meta.env_id is None and meta.road_spec is None
    assert meta.driver == tmp_path.name and meta.end_reason == "log_ended"


def test_a_stated_full_lock_replaces_the_udacity_one(tmp_path):
    log = _udacity_log(tmp_path / "driving_log.csv", False, "IMG/")
    units = LogUnits("normalised", 0.3, "right", "mph")
    import_log(log, "udacity", units=units, out=tmp_path / "out")
    assert load(tmp_path / "out")[0].commands[0, 0] == pytest.approx(-0.5 * 0.3)


def test_csv_units_are_converted_by_closed_forms(tmp_path):
    log = _csv(
        tmp_path / "log.csv",
        "t,wheel_deg,pedal,v_kmh\n0.0,10,0.5,36\n0.05,-20,-0.25,72\n0.10,0,1,0\n",
    )
    mapping = LogColumns(steer="wheel_deg", time="t", pedal="pedal", speed="v_kmh")
    import_log(log, mapping=mapping, units=LogUnits("deg", speed="km/h"), out=tmp_path / "out", driver="me")
    (episode,) = load(tmp_path / "out")
    np.testing.assert_allclose(episode.commands, [[math.radians(10), 2000.0], [math.radians(-20), -2000.0]])
    np.testing.assert_allclose(episode.infos["speed_mps"], [10.0, 20.0, 0.0])
    assert episode.sample_period_s == pytest.approx(0.05) and episode.metadata.source == "imported:csv"


def test_csv_force_datetimes_and_normalised_right_positive_steering(tmp_path):
    log = _csv(
        tmp_path / "log.csv",
        "when,steer,force_n\n10:00:00.000,0.5,1234.5\n10:00:00.200,-0.25,-6000\n10:00:00.400,0,0\n",
    )
    mapping = LogColumns(steer="steer", time="when", force="force_n")
    units = LogUnits("normalised", 0.2, "right", time_format="%H:%M:%S.%f")
    import_log(log, mapping=mapping, units=units, out=tmp_path / "out")
    (episode,) = load(tmp_path / "out")
    np.testing.assert_allclose(episode.commands, [[-0.1, 1234.5], [0.05, -6000.0]])
    assert "speed_mps" not in episode.infos  # a channel the log lacks is absent
    assert episode.sample_period_s == pytest.approx(0.2)


def test_gaps_split_episodes_and_irregular_timing_is_held_to_the_median_period(tmp_path):
    times = [0.0, 0.1, 0.25, 0.3, 0.4, 5.0, 5.1, 5.2, 9.0]
    rows = "".join(f"{t},{0.01 * k},{k / 10}\n" for k, t in enumerate(times))
    log = _csv(tmp_path / "log.csv", "t,steer,throttle\n" + rows)
    with pytest.warns(UserWarning, match=r"left out 1 run\(s\) shorter than one sample period .* rows 10-10"):
        imported = import_log(
            log, mapping=LogColumns(steer="steer", time="t", throttle="throttle"), out=tmp_path / "o"
        )
    assert imported.sample_period_s == pytest.approx(0.1)  # median of 0.1, 0.15, 0.05, 0.1, 0.1, 0.1
    first, second = load(tmp_path / "o")
    # grid 0, 0.1, 0.2, 0.3, 0.4 holds samples 0, 1, 1, 3, 4 (zero-order hold)
    np.testing.assert_array_equal(first.infos["log_row"], np.array([0, 1, 1, 3, 4]) + 2)
    np.testing.assert_allclose(first.commands[:, 0], [0.0, 0.01, 0.01, 0.03])
    np.testing.assert_allclose(first.commands[:, 1], 4000.0 * np.array([0.0, 0.1, 0.1, 0.3]))
    np.testing.assert_array_equal(second.infos["log_row"], [7, 8, 9])
    assert [e.metadata.end_reason for e in (first, second)] == ["time_gap", "time_gap"]
    assert imported.skipped == ((10, 10),)


@pytest.mark.parametrize("second", ["0.0", "-0.1"])
def test_timestamps_that_repeat_or_run_backwards_name_the_row(tmp_path, second):
    log = _csv(tmp_path / "log.csv", f"t,steer,force\n0.0,0,0\n0.1,0,0\n{second},0,0\n")
    with pytest.raises(
        ValueError, match=r"log.csv: row 4: time .* is not after row 3's .*timestamps must increase"
    ):
        import_log(log, mapping=LogColumns(steer="steer", time="t", force="force"), out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_an_unknown_column_lists_the_columns_found(tmp_path):
    log = _csv(tmp_path / "log.csv", "t,steer,force\n0.0,0,0\n")
    with pytest.raises(
        ValueError, match=r"no column 'gas' \(the throttle column\); the columns are \['t', 'steer'"
    ):
        import_log(log, mapping=LogColumns(steer="steer", time="t", throttle="gas"), out=tmp_path / "o")


def test_bad_cells_name_row_and_column(tmp_path):
    mapping = LogColumns(steer="steer", time="t", throttle="throttle")
    log = _csv(tmp_path / "log.csv", "t,steer,throttle\n0.0,0,0\n0.1,abc,0\n")
    with pytest.raises(ValueError, match=r"row 3, column 'steer': 'abc' is not a number"):
        import_log(log, mapping=mapping, out=tmp_path / "o")
    log = _csv(tmp_path / "log.csv", "t,steer,throttle\n0.0,0,0\n0.1,0,1.5\n")
    with pytest.raises(ValueError, match=r"row 3, column 'throttle': 1.5 is outside \[-1, 1\]"):
        import_log(log, mapping=mapping, out=tmp_path / "o")
    log = _udacity_log(tmp_path / "driving_log.csv", False, "IMG/")
    log.write_text(log.read_text().replace("center_2017_03_18_20_57_53_309", "centre"))
    with pytest.raises(ValueError, match=r"row 2, column 'center': .* is not an image named center_YYYY"):
        import_log(log, "udacity", out=tmp_path / "o")


@pytest.mark.parametrize("text", ["", "center,left,right,steering,throttle,brake,speed\n", "t,steer,force\n"])
def test_an_empty_log_is_refused(tmp_path, text):
    log = _csv(tmp_path / "log.csv", text)
    udacity = text.startswith("center") or not text
    with pytest.raises(ValueError, match=r"log.csv: (empty log|the log holds no samples)"):
        if udacity:
            import_log(log, "udacity", out=tmp_path / "o")
        else:
            import_log(log, mapping=LogColumns(steer="steer", time="t", force="force"), out=tmp_path / "o")


def test_imported_datasets_are_refused_by_replay_training_and_recording(tmp_path, capsys):
    out = tmp_path / "udacity-v0"
    import_log(_udacity_log(tmp_path / "driving_log.csv", False, "IMG/"), "udacity", out=out)
    with pytest.raises(ValueError, match=r"was imported from a log .*no env to replay on"):
        replay(out)
    with pytest.raises(ValueError, match=r"episode 0 was imported from a log .*holds commands only"):
        load_episodes(out)
    assert cli.main(["train", "--recordings", str(out), "--out", str(tmp_path / "m.npz")]) == 2
    assert "imported from a log (imported:udacity)" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"recorded in env None \(a dataset without an env, e.g. imported"):
        record(
            LaneKeepingDriver(),
            DriverInfo("lk", "scripted", {}),
            out,
            n_episodes=1,
            road_seed=0,
            road_length_m=120.0,
            mode="append",
            progress=False,
        )
    env_recording = record(
        LaneKeepingDriver(),
        DriverInfo("lk", "scripted", {}),
        tmp_path / "lk",
        n_episodes=1,
        road_seed=0,
        road_length_m=120.0,
        progress=False,
    )
    assert load(env_recording)[0].sample_period_s == DT_S


def test_the_command_checks_its_output_first_and_reports_the_episodes(tmp_path, capsys):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "file").write_text("x")
    missing = str(tmp_path / "missing.csv")
    assert cli.main(["import-log", "--format", "udacity", missing, "--out", str(tmp_path / "taken")]) == 2
    assert (
        "--out " in (err := capsys.readouterr().err) and "exists and is not a dataset" in err
    )  # before the log
    log = _udacity_log(tmp_path / "driving_log.csv", True, "IMG/")
    args = ["import-log", "--format", "udacity", str(log), "--out", str(tmp_path / "u-v0")]
    assert cli.main([*args, "--steer", "steering"]) == 2
    assert "--steer: the udacity format has its own columns" in capsys.readouterr().err
    assert cli.main(args) == 0
    assert "1 episode(s) at a sample period of 0.1 s" in capsys.readouterr().out
    assert cli.main(["import-log", "--format", "csv", str(log), "--out", str(tmp_path / "c")]) == 2
    assert "--format csv needs --time COL" in capsys.readouterr().err


def test_an_imported_episode_is_not_held_to_the_envs_time_limit(tmp_path):
    n_rows = 16_000  # 320 s at 50 Hz: longer than HCSDriving-v0's 300 s (15,000 steps)
    rows = "".join(f"{0.02 * k:.2f},0,0\n" for k in range(n_rows))
    log = _csv(tmp_path / "log.csv", "t,steer,force\n" + rows)
    import_log(log, mapping=LogColumns(steer="steer", time="t", force="force"), out=tmp_path / "o")
    assert load(tmp_path / "o")[0].n_steps == n_rows - 1
