#!/bin/bash
# Install the follower car's software on its Raspberry Pi (Raspberry Pi OS Bookworm or later)
# as a systemd service. Run from a checkout of this repository, on the Pi:
#
#     sudo deploy/install.sh            # install and enable (starts at the next boot)
#     sudo deploy/install.sh --now      # ... and start it now
#
# What it does (idempotent, safe to run again after a git pull):
#   1. apt: numpy, scipy, OpenCV, picamera2, gpiozero, lgpio from Raspberry Pi OS, and polkitd;
#   2. a system user "follower" in the gpio and video groups, no login shell;
#   3. a virtualenv /opt/follower-car/venv that sees those apt packages, with filterpy at the version
#      of deploy/requirements-car.txt (exported from uv.lock by 'make lock': the version the suite ran)
#      and this repository pip-installed --no-deps (nothing else: never MuJoCo, never matplotlib);
#      numpy, scipy and OpenCV are the Raspberry Pi OS release's own (its picamera2 is built on them);
#   4. /etc/follower-car/params.toml (kept if present), the unit, the polkit rule for poweroff;
#   5. systemctl enable follower-car.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PREFIX=/opt/follower-car
VENV="$PREFIX/venv"
USER_NAME=follower
START_NOW=0
[[ "${1:-}" == "--now" ]] && START_NOW=1

if [[ $EUID -ne 0 ]]; then
    echo "install.sh: run as root: sudo $0 $*" >&2
    exit 1
fi

echo "== apt packages"
apt-get update
apt-get install -y --no-install-recommends \
    python3-venv python3-pip python3-numpy python3-scipy python3-opencv \
    python3-picamera2 python3-gpiozero python3-lgpio polkitd

echo "== user $USER_NAME (groups gpio, video)"
if ! id -u "$USER_NAME" >/dev/null 2>&1; then
    useradd --system --user-group --home-dir /var/lib/follower-car --no-create-home \
        --shell /usr/sbin/nologin --groups gpio,video "$USER_NAME"
else
    usermod -a -G gpio,video "$USER_NAME"
fi

echo "== virtualenv $VENV"
install -d "$PREFIX"
[[ -x "$VENV/bin/python" ]] || python3 -m venv --system-site-packages "$VENV"
# The locked filterpy; its metadata asks for matplotlib, which the controller never imports.
"$VENV/bin/pip" install --no-deps --require-virtualenv -r "$REPO/deploy/requirements-car.txt"
# numpy comes from apt, filterpy from the line above; the twin's extras are not installed.
"$VENV/bin/pip" install --no-deps "$REPO"
"$VENV/bin/python" - <<'PY'
import importlib.util, sys
import controller.car, filterpy.kalman, gpiozero, lgpio, numpy, picamera2, scipy  # noqa: F401
heavy = [m for m in ("mujoco", "dm_control") if importlib.util.find_spec(m) is not None]
sys.exit(f"unexpected packages in the car's venv: {heavy}" if heavy else 0)
PY
install -m 644 "$REPO/README.md" "$PREFIX/README.md"

echo "== configuration and service"
install -d /etc/follower-car
if [[ ! -e /etc/follower-car/params.toml ]]; then
    install -m 644 "$REPO/deploy/params.toml" /etc/follower-car/params.toml
else
    echo "keeping the existing /etc/follower-car/params.toml"
fi
install -m 644 "$REPO/deploy/follower-car.service" /etc/systemd/system/follower-car.service
install -d /etc/polkit-1/rules.d
install -m 644 "$REPO/deploy/follower-car.rules" /etc/polkit-1/rules.d/50-follower-car.rules

for cmdline in /boot/firmware/cmdline.txt /boot/cmdline.txt; do
    if [[ -f "$cmdline" ]] && grep -Eq 'console=(serial0|ttyAMA0|ttyS0)' "$cmdline"; then
        echo "WARNING: the serial console uses GPIO 14, the shutdown button's pin." >&2
        echo "         Turn it off: sudo raspi-config -> Interface Options -> Serial Port -> login shell: No" >&2
    fi
done

systemctl daemon-reload
systemctl enable follower-car.service
if [[ $START_NOW -eq 1 ]]; then
    systemctl restart follower-car.service
fi
echo "== done: 'systemctl status follower-car', logs with 'journalctl -u follower-car -f'"
