"""Render an annotated video of a flight from its flight log.

    redline-flight-video LOG [--out flight.mp4] [--scale 4] [--fps F]
    redline-flight-video LOG --still 12.5 --out frame.png     # one frame, as PNG

Each video frame shows the camera frame (left) and the IPS's binary mask (right), both with
the annulus, the searched arc sector, the virtual target point (VTP), the end marker, and a
status line (time, mission state, pixel errors, setpoint). The IPS results come from
replaying the recorded frames through the recorded parameters (bit-exact, mask included); a
warning says so if they no longer match the recording. .mp4 is written with the mp4v codec,
.avi with MJPG (cv2.VideoWriter).
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from companion.core.ips import IpsResult
from companion.core.types import Decision
from companion.flightlog import FlightLog, FlightLogError, FrameCall, read_flight_log
from companion.replay import first_difference, replay_calls
from companion.view.overlay import camera_and_mask

from .report import Failure, report

PROG = "redline-flight-video"
log = logging.getLogger("flight_video")

U8 = NDArray[np.uint8]
WHITE = (255, 255, 255)  # status text, BGR
BAR_PX = 56  # status bar height


@dataclass(frozen=True)
class Annotated:
    """One frame to draw: the call, its replayed IPS result, the state it ran in."""

    call: FrameCall
    ips: IpsResult
    decision: Decision | None  # the latest step's decision before this frame


def annotated_frames(flight: FlightLog) -> tuple[list[Annotated], int]:
    """Replay the log; (frames to draw, number whose IPS result differs from the recording)."""
    out: list[Annotated] = []
    last: Decision | None = None
    differing = 0
    for r in replay_calls(flight):
        if r.decision is not None:
            last = r.decision
        elif r.ips is not None and isinstance(r.call, FrameCall):
            if r.recorded is not None and first_difference(r.recorded, r.replayed, "ips"):
                differing += 1
            out.append(Annotated(r.call, r.ips, last))
    return out, differing


def _status(a: Annotated) -> list[str]:
    r, d = a.ips, a.decision
    state = d.state.name if d else "-"
    vtp = f"VTP e=({r.error_px[0]:+.1f}, {r.error_px[1]:+.1f}) px" if r.flag_vtp else "no VTP"
    marker = (f"marker e=({r.marker_error_px[0]:+.1f}, {r.marker_error_px[1]:+.1f}) px"
              if r.flag_marker else ("marker: none" if r.marker_checked else "marker: off"))
    first = f"t={a.call.t_s:7.2f} s  {state:<12} {vtp}   {marker}"
    second = ""
    if d is not None:
        sp = d.setpoint
        second = (f"setpoint N {sp.north_m:+.3f} E {sp.east_m:+.3f} D {sp.down_m:+.3f} m"
                  f"{'  LAND' if d.land else ''}{'  (' + d.reason + ')' if d.reason else ''}")
    return [first, second]


def compose(a: Annotated, scale: int) -> U8:
    """The annotated BGR video frame: camera | mask, status bar below."""
    panel = cv2.cvtColor(camera_and_mask(a.call.rgb(), a.ips, scale), cv2.COLOR_RGB2BGR)
    bar = np.full((BAR_PX, panel.shape[1], 3), 24, np.uint8)
    for i, text in enumerate(_status(a)):
        cv2.putText(bar, text, (8, 22 + 24 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.55, WHITE, 1,
                    cv2.LINE_AA)
    return np.ascontiguousarray(np.concatenate([panel, bar], axis=0))


def write_video(frames: list[Annotated], out: Path, scale: int, fps: float) -> int:
    """Write the video; returns the number of frames written."""
    if not frames:
        raise FlightLogError("the log holds no frames to render")
    first = compose(frames[0], scale)
    fourcc = cv2.VideoWriter.fourcc(*("MJPG" if out.suffix.lower() == ".avi" else "mp4v"))
    writer = cv2.VideoWriter(str(out), fourcc, fps, (first.shape[1], first.shape[0]))
    if not writer.isOpened():
        raise FlightLogError(f"cv2.VideoWriter cannot write {out} (try an .avi name)")
    try:
        writer.write(first)
        for a in frames[1:]:
            writer.write(compose(a, scale))
    finally:
        writer.release()
    return len(frames)


def _camera_fps(frames: list[Annotated]) -> float:
    t = np.array([a.call.t_s for a in frames])
    if t.size < 2:
        return 5.0
    return float(1.0 / np.median(np.diff(t)))


def _render(args: argparse.Namespace) -> Path:
    """Write the video (or the --still PNG) of ``args.log``; returns its path."""
    flight = read_flight_log(args.log)
    frames, differing = annotated_frames(flight)
    if differing:
        log.warning("%d of %d IPS results differ from the recording (the core changed "
                    "since the flight): the video shows today's results", differing,
                    len(frames))
    if args.still is not None:
        if not frames:
            raise FlightLogError("the log holds no frames")
        a = min(frames, key=lambda f: abs(f.call.t_s - args.still))
        out: Path = args.out or flight.path.with_name(f"flight-{a.call.t_s:.1f}.png")
        if not cv2.imwrite(str(out), compose(a, args.scale)):
            raise FlightLogError(f"cannot write {out}")
        return out
    out = args.out or flight.path.with_suffix(".mp4")
    n = write_video(frames, out, args.scale, args.fps or _camera_fps(frames))
    log.info("%d frames at %.1f fps", n, args.fps or _camera_fps(frames))
    return out


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    ap = argparse.ArgumentParser(prog=PROG, description=(__doc__ or "").split("\n\n")[0],
                                 epilog="exit codes: 0 written, 2 bad log or output")
    ap.add_argument("log", help="flight log folder or .mcap file")
    ap.add_argument("--out", type=Path, help="video (.mp4, .avi) or, with --still, PNG "
                                             "(default: flight.mp4 / flight-T.png beside the log)")
    ap.add_argument("--scale", type=int, default=4, help="upscaling of the camera frame "
                                                         "(default: %(default)s)")
    ap.add_argument("--fps", type=float, help="video frame rate (default: the camera's, so the "
                                              "video plays in real time)")
    ap.add_argument("--still", type=float, metavar="T",
                    help="write only the frame nearest to flight time T seconds, as a PNG")
    args = ap.parse_args(argv)
    if not 1 <= args.scale <= 16:
        ap.error("--scale must be in 1..16")
    return report(PROG, lambda: _render(args), Failure((FlightLogError,), 2))


if __name__ == "__main__":
    raise SystemExit(main())
