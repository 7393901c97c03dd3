"""The follower car itself (report Section III): Pi camera, L293D motors, LEDs, buttons, main loop.

The same ``controller.Follower`` as in the twin runs here unchanged; this package only
adds the hardware around it. It imports on any PC: picamera2, gpiozero, lgpio and OpenCV
are imported by the classes that need them (``controller.car.deps``).

    camera.py    frame sources: PiCamera (picamera2), UsbCamera (OpenCV), RecordedRunSource
    drive.py     L293DDrive: PWM on the enable pins, direction on the inputs
    panel.py     Panel: the five status LEDs and the two buttons
    safety.py    SafetyGuard (every safe stop), Watchdog, SIGINT / SIGTERM handling
    recorder.py  a drive's run folder: telemetry.csv and frames for follower-replay
    loop.py      Car: the main loop
    config.py    CarParams: pins, PWM, camera, timings (the [car] table of a params file)
    launch.py    the controller session follower-car runs (its parsing: cli/car.py)
"""
from controller.car.camera import Frame, PiCamera, RecordedRunSource, SourceEnded, UsbCamera
from controller.car.config import CarParams, load_config
from controller.car.drive import DutyOutOfRange, L293DDrive
from controller.car.loop import Car
from controller.car.panel import Panel
from controller.car.safety import SafetyGuard, Watchdog

__all__ = ["Car", "CarParams", "DutyOutOfRange", "Frame", "L293DDrive", "Panel", "PiCamera",
           "RecordedRunSource", "SafetyGuard", "SourceEnded", "UsbCamera", "Watchdog", "load_config"]
