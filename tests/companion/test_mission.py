"""The mission state machine: the paper's transitions and the safe state around them."""

from companion.core.mission import MissionStateMachine, VisionFlags
from companion.core.params import MissionParams, PlannerParams
from companion.core.types import MissionState, Telemetry

LINE = VisionFlags(flag_vtp=True, flag_marker=False, marker_error_px=(0.0, 0.0))
NOTHING = VisionFlags(flag_vtp=False, flag_marker=False, marker_error_px=(0.0, 0.0))


def marker(ex: float, ey: float) -> VisionFlags:
    return VisionFlags(flag_vtp=False, flag_marker=True, marker_error_px=(ex, ey))


def tel(height: float = 1.1, landed: bool = False) -> Telemetry:
    return Telemetry((0.0, 0.0, -height), (0.0, 0.0, 0.0), 0.0, landed)


def machine() -> MissionStateMachine:
    return MissionStateMachine(MissionParams(lost_hold_s=2.0, frame_timeout_s=1.0),
                               PlannerParams())


def test_paper_sequence_takeoff_follow_marker_land() -> None:
    m = machine()
    assert m.update(0.0, tel(height=0.5), LINE, 0.0) is MissionState.TAKEOFF  # too low
    assert m.update(0.2, tel(), LINE, 0.2) is MissionState.FOLLOWING
    assert m.update(0.4, tel(), LINE, 0.4) is MissionState.FOLLOWING
    assert m.update(0.6, tel(), marker(10.0, 0.0), 0.6) is MissionState.END_MARKER
    assert m.update(0.8, tel(), marker(3.0, 0.0), 0.8) is MissionState.END_MARKER  # > 2.5 px
    assert m.update(1.0, tel(), marker(1.0, 1.0), 1.0) is MissionState.LANDING
    assert m.update(1.5, tel(height=0.3), None, 1.0) is MissionState.LANDING
    assert m.update(2.0, tel(height=0.0, landed=True), None, 1.0) is MissionState.LANDED
    assert m.reason is None


def test_line_lost_holds_then_lands_after_timeout() -> None:
    m = machine()
    m.update(0.0, tel(), LINE, 0.0)
    assert m.update(0.2, tel(), NOTHING, 0.2) is MissionState.HOLDING
    assert m.reason == "line lost with no marker in view"
    assert m.update(1.0, tel(), NOTHING, 1.0) is MissionState.HOLDING
    assert m.update(2.3, tel(), NOTHING, 2.2) is MissionState.SAFE_LANDING
    assert m.update(4.0, tel(height=0.0, landed=True), None, 2.2) is MissionState.LANDED
    assert m.reason is not None and "line lost" in m.reason


def test_line_found_again_resumes_following() -> None:
    m = machine()
    m.update(0.0, tel(), LINE, 0.0)
    m.update(0.2, tel(), NOTHING, 0.2)
    assert m.update(0.4, tel(), LINE, 0.4) is MissionState.FOLLOWING


def test_frames_stopping_holds_then_lands() -> None:
    m = machine()
    m.update(0.0, tel(), LINE, 0.0)
    assert m.update(0.9, tel(), None, 0.0) is MissionState.FOLLOWING
    assert m.update(1.1, tel(), None, 0.0) is MissionState.HOLDING
    assert m.reason == "camera frames stopped"
    assert m.update(3.2, tel(), None, 0.0) is MissionState.SAFE_LANDING


def test_no_frame_at_all_after_takeoff_holds() -> None:
    m = machine()
    assert m.update(0.5, tel(height=0.4), None, None) is MissionState.TAKEOFF
    assert m.update(3.0, tel(), None, None) is MissionState.HOLDING


def test_marker_lost_holds_and_only_the_marker_resumes() -> None:
    m = machine()
    m.update(0.0, tel(), LINE, 0.0)
    m.update(0.2, tel(), marker(8.0, 0.0), 0.2)
    assert m.update(0.4, tel(), NOTHING, 0.4) is MissionState.HOLDING
    assert m.reason == "marker lost"
    assert m.update(0.6, tel(), LINE, 0.6) is MissionState.HOLDING  # no going back to the line
    assert m.update(0.8, tel(), marker(5.0, 0.0), 0.8) is MissionState.END_MARKER


def test_a_tracker_s_marker_lost_with_new_line_in_view_resumes_following() -> None:
    """Redline's tracker (a searching pilot) sees only line not yet flown: a 'marker' lost with
    such a line in view was a blob beside the way on, and the mission follows on."""
    m = MissionStateMachine(MissionParams(lost_hold_s=2.0), PlannerParams(), search_hold_s=6.0)
    m.update(0.0, tel(), LINE, 0.0)
    m.update(0.2, tel(), marker(8.0, 0.0), 0.2)
    assert m.update(0.4, tel(), NOTHING, 0.4) is MissionState.HOLDING
    assert m.update(0.6, tel(), LINE, 0.6) is MissionState.FOLLOWING


def test_losing_the_line_end_over_and_over_still_lands() -> None:
    """At a dead end the vehicle re-finds and loses the line's end: the hold must still expire."""
    m = machine()  # lost_hold_s = 2.0, recovered_s = 1.0
    m.update(0.0, tel(), LINE, 0.0)
    landed_at = None
    for i in range(1, 20):  # lost at 0.2, 0.6, 1.0, ...; found at 0.4, 0.8, ...
        t = 0.2 * i
        state = m.update(t, tel(), NOTHING if i % 2 else LINE, t)
        if state is MissionState.SAFE_LANDING:
            landed_at = t
            break
    assert landed_at is not None and landed_at <= 2.6  # first loss at 0.2 + 2 s hold


def test_a_loss_is_forgotten_after_following_again() -> None:
    m = machine()
    m.update(0.0, tel(), LINE, 0.0)
    m.update(0.2, tel(), NOTHING, 0.2)  # lost at 0.2
    m.update(1.6, tel(), LINE, 1.6)  # found again
    assert m.update(2.8, tel(), LINE, 2.8) is MissionState.FOLLOWING  # 1.2 s > recovered_s
    assert m.update(3.0, tel(), NOTHING, 3.0) is MissionState.HOLDING
    assert m.update(4.5, tel(), NOTHING, 4.5) is MissionState.HOLDING  # a fresh 2 s hold
    assert m.update(5.1, tel(), NOTHING, 5.1) is MissionState.SAFE_LANDING


def test_a_marker_never_centred_lands_where_it_is_after_the_centring_timeout() -> None:
    m = MissionStateMachine(MissionParams(centring_timeout_s=5.0), PlannerParams())
    m.update(0.0, tel(), LINE, 0.0)
    assert m.update(1.0, tel(), marker(10.0, 0.0), 1.0) is MissionState.END_MARKER
    for t in (2.0, 3.0, 4.0, 5.9):  # circling the disc, never within 2.5 px
        assert m.update(t, tel(), marker(-8.0, 6.0), t) is MissionState.END_MARKER
    assert m.update(6.0, tel(), marker(8.0, 0.0), 6.0) is MissionState.LANDING
    assert m.reason == "marker not centred within 5 s: landing where it is"


def test_a_take_off_that_never_sees_the_line_lands_after_the_search_time() -> None:
    m = MissionStateMachine(MissionParams(line_search_s=5.0), PlannerParams())
    for t in (0.0, 1.0, 2.0):  # still climbing: the search time has not started
        assert m.update(t, tel(height=0.5), NOTHING, t) is MissionState.TAKEOFF
    for t in (3.0, 5.0, 7.9):  # hovering from 3 s, frames coming, no line
        assert m.update(t, tel(), NOTHING, t) is MissionState.TAKEOFF
    assert m.update(8.0, tel(), NOTHING, 8.0) is MissionState.SAFE_LANDING
    assert m.reason == "no line in view 5 s after take-off; landing where it is"
    seen = MissionStateMachine(MissionParams(line_search_s=5.0), PlannerParams())
    seen.update(3.0, tel(), NOTHING, 3.0)
    assert seen.update(7.9, tel(), LINE, 7.9) is MissionState.FOLLOWING
    assert seen.update(20.0, tel(), LINE, 20.0) is MissionState.FOLLOWING


def test_a_search_for_the_lost_line_holds_longer_and_only_for_a_lost_line() -> None:
    """Redline's tracker searches while the line is lost (search_hold_s 5 s here): that hold
    lasts 5 s; frames stopping still lands after lost_hold_s (2 s)."""
    params = MissionParams(lost_hold_s=2.0, frame_timeout_s=1.0)
    lost = MissionStateMachine(params, PlannerParams(), search_hold_s=5.0)
    lost.update(0.0, tel(), LINE, 0.0)
    assert lost.update(0.2, tel(), NOTHING, 0.2) is MissionState.HOLDING and lost.searching
    assert lost.update(5.0, tel(), NOTHING, 5.0) is MissionState.HOLDING
    assert lost.update(5.3, tel(), NOTHING, 5.3) is MissionState.SAFE_LANDING
    assert not lost.searching
    stopped = MissionStateMachine(params, PlannerParams(), search_hold_s=5.0)
    stopped.update(0.0, tel(), LINE, 0.0)
    assert stopped.update(1.1, tel(), None, 0.0) is MissionState.HOLDING
    assert not stopped.searching
    assert stopped.update(3.2, tel(), None, 0.0) is MissionState.SAFE_LANDING
