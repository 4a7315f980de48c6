"""The real-time mission: the companion core flying a vehicle over a link, on the wall clock.

Sequence: connect, wait for a healthy vehicle, open the camera (first frame), arm, take off;
once the take-off has climbed to within 0.1 m of its altitude, stream setpoints (a steady
``setpoint_rate_hz`` from their own thread), and after ``offboard_prestream_s`` of them enter
offboard (PX4 OFFBOARD, ArduPilot GUIDED). The IPS and the pilot run on every new frame as
it arrives (its setpoint goes out at once), and the pilot every planner period (5 ms) in
between; when the pilot says land, the autopilot's landing is commanded, the
stream stops, and the mission ends once the vehicle is on the ground and disarmed (the companion
disarms it itself after ``disarm_after_landed_s`` on the ground).

With a :class:`~companion.view.live.LiveFeed` (``companion run --view``, ``--foxglove``) every
call of the core is handed to the live views as well, without waiting for them. With a
:class:`~companion.flightlog.FlightRecorder`, every call of the companion core (each
frame with its arrival time, each step's telemetry and decision) and the companion's log
messages are recorded as the flight goes, for ``companion replay``; the MAVLink traffic goes
to the .tlog beside it through the link (see ``companion.cli``).

:mod:`~companion.runtime.mission` sets the mission up and runs it,
:mod:`~companion.runtime.flight` is its loop from take-off to the ground,
:mod:`~companion.runtime.context` what the set-up hands the loop,
:mod:`~companion.runtime.setpoint_streamer` the setpoint stream's thread,
:mod:`~companion.runtime.outcome` how it ends (the exit codes), and
:mod:`~companion.runtime.params` its timing. They wait on :mod:`companion.clock`.
"""
