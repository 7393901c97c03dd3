"""controller/car/loop.py: the pins and LEDs follow the Follower's commands; buttons; the log as it goes."""
import itertools
import threading
import time

import numpy as np
import pytest

from controller.params import preset
from controller.replay import replay
from controller.runlog import load_run
from controller.telemetry import read_telemetry
from tests.car_support import TEST_CAR, Board, ScriptedCamera, make_car


@pytest.fixture
def board():
    b = Board()
    yield b
    b.close()


def collapse(values):
    """What a pin that records only changes shows for this sequence of writes."""
    return [v for v, _ in itertools.groupby(values)]


def test_pins_and_leds_follow_every_command(board, real_runs, tmp_path):
    run_dir = real_runs / "leftTurnKalman"
    seen = []  # the board when frame i is asked for: it shows the command of frame i - 1

    def look(i):
        seen.append(dict(pwm=board.pwm(), forward=(board.pin(6).state, board.pin(23).state),
                         backward=(board.pin(22).state, board.pin(24).state),
                         turn=(board.led("left_turn"), board.led("right_turn")),
                         active=board.led("active"), ready=board.led("ready")))

    camera = ScriptedCamera(run_dir, period_s=0.0, on_read=look)
    assert make_car(board, camera, log_dir=tmp_path / "run").run() == 0
    log = read_telemetry(tmp_path / "run" / "telemetry.csv")
    expected = replay(load_run(run_dir), preset("flown2019")).replayed
    assert np.array_equal(log["duty_left"], expected["duty_left"])
    n = len(log["t_s"])
    assert n == 91 and len(seen) == n + 1
    # Every write reached the pins, in order, and nothing else did.
    assert [v for _, v in board.pin(12).changes] == collapse(list(log["duty_left"]) + [0.0])
    assert [v for _, v in board.pin(13).changes] == collapse(list(log["duty_right"]) + [0.0])
    for i in range(1, n + 1):
        duty_left, duty_right = log["duty_left"][i - 1], log["duty_right"][i - 1]
        s = seen[i]
        assert s["pwm"] == (duty_left, duty_right)
        assert s["forward"] == (duty_left > 0, duty_right > 0) and s["backward"] == (False, False)
        assert s["turn"] == (duty_right - duty_left > 0.05, duty_left - duty_right > 0.05)
        assert s["active"] and s["ready"]
    assert {s["turn"] for s in seen[1:]} >= {(True, False), (False, True)}  # both signals were used
    assert seen[0]["pwm"] == (0.0, 0.0) and seen[0]["ready"]
    assert not board.led("ready") and not board.led("active") and board.pwm() == (0.0, 0.0)


def test_telemetry_and_frames_are_on_disk_before_the_next_frame(board, real_runs, tmp_path):
    run_dir = real_runs / "leftTurnKalman"
    out = tmp_path / "run"
    on_disk = []

    def look(i):
        if out.exists():
            rows = (out / "telemetry.csv").read_text().count("\n") - 1
            raw = (out / "frames.u8").stat().st_size
            on_disk.append((i, rows, raw))

    camera = ScriptedCamera(run_dir, period_s=0.0, n_frames=20, on_read=look)
    assert make_car(board, camera, log_dir=out, save_frames=True).run() == 0
    assert on_disk == [(i, i, i * 60 * 80 * 3) for i in range(21)]
    assert not (out / "frames.u8").exists()
    rec = load_run(out)
    assert np.array_equal(rec.camera, load_run(run_dir).camera[:20])
    assert list(np.load(out / "frames.npz")["frame"]) == list(range(20))


def test_start_stop_button_starts_and_stops_drives_and_shutdown_ends(board, real_runs, tmp_path):
    run_dir = real_runs / "leftTurnKalman"
    shutdowns, states = [], {}
    camera = ScriptedCamera(run_dir, period_s=0.02)

    def drive_frames(n):
        """Wait (on a loaded machine too) until the camera has handed out ``n`` more frames."""
        target, deadline = len(camera.returned_at) + n, time.monotonic() + 10
        while len(camera.returned_at) < target and time.monotonic() < deadline:
            time.sleep(0.01)

    def script():
        time.sleep(0.1)
        states["idle"] = (board.led("ready"), board.led("active"), board.pwm())
        board.press("start_stop")
        drive_frames(8)
        states["driving"] = (board.led("active"), board.pwm())
        t = time.monotonic()
        board.press("start_stop")
        states["stopped_before_press_returned"] = board.stopped_at(t) <= time.monotonic()
        states["stopped"] = (board.led("active"), board.led("error"), board.pwm())
        time.sleep(0.2)
        board.press("start_stop")
        drive_frames(8)
        board.press("shutdown", hold_s=TEST_CAR.long_press_s + 0.1)

    presser = threading.Thread(target=script)
    presser.start()
    car = make_car(board, camera, log_dir=tmp_path / "run",
                   wait_for_start=True, shutdown=lambda: shutdowns.append(time.monotonic()))
    assert car.run() == 0
    presser.join()
    assert states["idle"] == (True, False, (0.0, 0.0))
    assert states["driving"][0] and min(states["driving"][1]) > 0
    # The button stops the motors from its own thread, not at the loop's next frame.
    assert states["stopped_before_press_returned"]
    assert states["stopped"] == (False, False, (0.0, 0.0))
    assert len(shutdowns) == 1
    # Two drives, two run folders, each a fresh Follower from frame 0, each replayable.
    assert car.run_dirs == [tmp_path / "run", tmp_path / "run-2"]
    for folder in car.run_dirs:
        log = read_telemetry(folder / "telemetry.csv")
        assert 5 <= len(log["frame"]) and log["frame"][0] == 0
    assert board.pwm() == (0.0, 0.0) and not board.led("ready")
