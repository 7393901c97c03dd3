"""``twin view``, and the web viewer's options ``twin run --view`` shares: watch a run in a browser.

    twin run circle --view                 # live, paced at real time; open the printed URL
    twin run circle --view --speed max
    twin view out/circle                   # a finished run: play, pause, scrub

The viewer is MuJoCo Studio's web viewer (``twin.viz.web_viewer``). It has no authentication:
it listens on 127.0.0.1 unless ``--host`` names another address (then it warns), and never
opens a browser. Nothing heavy is imported at the top (``twin --help``).
"""
from __future__ import annotations

import argparse
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Optional

DEFAULT_CONNECT_TIMEOUT_S = 120.0


def add_viewer_options(parser: argparse.ArgumentParser) -> None:
    """``--host``, ``--port``, ``--connect-timeout`` and ``--speed``."""
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1, this machine only; any other address makes "
                             "the viewer, which has no authentication, reachable from other machines)")
    parser.add_argument("--port", type=int, default=0, help="port of the page (default: the first free from 8080)")
    parser.add_argument("--connect-timeout", type=float, default=DEFAULT_CONNECT_TIMEOUT_S, metavar="S",
                        help=f"wait this long for a browser to open the page (default {DEFAULT_CONNECT_TIMEOUT_S:g} s; "
                             "0: do not wait)")
    parser.add_argument("--speed", default=None, metavar="X",
                        help="times real time, or 'max' (default 1; a live run at 'max' is not paced)")


def add_live_options(parser: argparse.ArgumentParser) -> None:
    """``twin run``'s ``--view`` and the viewer's options."""
    parser.add_argument("--view", action="store_true",
                        help="watch the run in a browser as it runs (MuJoCo's web viewer; prints the URL to open; "
                             "waits for the browser, then runs at --speed; implies --save-frames)")
    add_viewer_options(parser)


@contextmanager
def live_observer(args: argparse.Namespace, rate_hz: float) -> Iterator[Optional[Any]]:
    """``twin run``'s per-frame observer: a ``twin.viz.live_view.LiveView`` with ``--view``, else None
    (and ``ValueError`` for a viewer option given without ``--view``)."""
    if not args.view:
        defaults = {"speed": None, "host": "127.0.0.1", "port": 0, "connect_timeout": DEFAULT_CONNECT_TIMEOUT_S}
        given = [name for name, default in defaults.items() if getattr(args, name) != default]
        if given:
            raise ValueError(f"--{given[0].replace('_', '-')}: only with --view")
        yield None
        return
    from twin.viz.live_view import LiveView, parse_speed

    with LiveView(view_options(args), speed=parse_speed(args.speed or "1"), rate_hz=rate_hz,
                  title=f"twin run {args.scenario}") as live:
        yield live
    print(f"watch it again: twin view {args.out}")


def view_options(args: argparse.Namespace):
    """The ``ViewOptions`` of the options (``ValueError`` naming a bad one)."""
    from twin.viz.web_viewer import ViewOptions

    return ViewOptions(host=args.host, port=args.port, connect_timeout_s=args.connect_timeout)


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``view`` to the ``twin`` subparsers."""
    view = subparsers.add_parser("view", help="play a finished run in the browser (MuJoCo's web viewer)")
    view.add_argument("run_dir", type=Path, help="a `twin run` folder, a re-enactment's folder or a sweep's kept cell")
    add_viewer_options(view)
    view.set_defaults(handler=_view)


def _view(args: argparse.Namespace) -> None:
    from twin.viz.live_view import parse_speed
    from twin.viz.playback import play

    speed = parse_speed(args.speed or "1")
    if speed is None:
        raise ValueError("--speed: a playback needs a factor of real time, not 'max'")
    try:
        play(args.run_dir, view_options(args), speed=speed)
    except KeyboardInterrupt:  # the way to stop a playback
        print("viewer stopped")
