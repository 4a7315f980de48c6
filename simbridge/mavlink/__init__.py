"""simbridge as a MAVLink vehicle: a PX4 or ArduPilot Copter persona over the simulated autopilot,
and a camera component advertising the MJPEG stream.

Layers, outside in:

* :mod:`.link` -- one pymavlink connection (udpout, udpin, tcpin, tcp, serial), MAVLink 2, per
  component sequence numbers, corrupt packets counted and dropped;
* :mod:`.server` -- routes messages between links and components, sends heartbeats, STATUSTEXT
  and each link's telemetry streams;
* :mod:`.persona` -- the persona: commands, parameters, streams, position targets, all
  translated to and from :class:`simbridge.autopilot.autopilot.Autopilot`, with a flight stack
  (:mod:`.stack`; :mod:`.px4`, :mod:`.ardupilot`) for what differs (mode encoding, take-off,
  parameter names, stream defaults);
* :mod:`.camera_component` -- CAMERA_INFORMATION and VIDEO_STREAM_INFORMATION (compid 100);
* :mod:`.messages`, :mod:`.statustext`, :mod:`.streams`, :mod:`.params`, :mod:`.geo` -- pure
  helpers.

The protocol facts followed are in docs/mavlink.md; each module says what it imitates.
"""

from simbridge.mavlink.ardupilot import ardupilot_persona
from simbridge.mavlink.camera_component import CameraComponent
from simbridge.mavlink.geo import Home
from simbridge.mavlink.link import LinkOpenError, MavlinkLink
from simbridge.mavlink.persona import Persona
from simbridge.mavlink.px4 import px4_persona
from simbridge.mavlink.server import MavlinkServer

__all__ = [
    "CameraComponent",
    "Home",
    "LinkOpenError",
    "MavlinkLink",
    "MavlinkServer",
    "Persona",
    "ardupilot_persona",
    "px4_persona",
]
