"""The vehicle on the wire: links in, a persona and a camera component, telemetry out.

:meth:`MavlinkServer.receive` reads every link and routes each message: addressed to another
system, or to a component we do not have, it is dropped; to the camera (compid 100, or a
broadcast camera request) it goes to the :class:`CameraComponent`; everything else to the
persona. Replies go back on the link the request came in on, from the answering component.
:meth:`MavlinkServer.emit` sends the 1 Hz heartbeats (and, as ArduPilot does, one at once when
the armed state or the mode changes; PX4 does not, so a switch shows up to a second later:
``FlightStack.heartbeat_on_change``), STATUSTEXT, and every
link's due telemetry; a persona rebooting on purpose sends and hears nothing. Both take the
simulated time; neither blocks. With signing on, the links
refuse every unsigned or wrongly signed packet before it is routed (:mod:`simbridge.mavlink.link`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Protocol

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.mavlink.camera_component import CameraComponent, is_camera_command
from simbridge.mavlink.messages import Message
from simbridge.mavlink.persona import AUTOPILOT_COMPID, Persona

log = logging.getLogger(__name__)

HEARTBEAT_PERIOD_S = 1.0  # MAVLink heartbeat convention (MAVSDK drops a link after 3 s)


class Link(Protocol):
    """What the server needs of a link (:class:`simbridge.mavlink.link.MavlinkLink`)."""

    name: str
    profile: str

    def poll(self) -> list[Message]: ...

    def send(self, msg: Message, compid: int) -> None: ...

    def send_raw(self, buf: bytes) -> None: ...

    def close(self) -> None: ...


class MavlinkServer:
    """Routes between links and components (see the module docstring)."""

    def __init__(
        self, persona: Persona, links: Sequence[Link], camera: CameraComponent | None = None
    ) -> None:
        self.persona = persona
        self.links = list(links)
        self.camera = camera
        self.sysid = persona.sysid
        self._next_heartbeat_s = 0.0
        self._last_state: tuple[int, int, int] | None = None
        self.handled = 0
        self.handler_errors = 0
        self._routes: dict[tuple[int, int], set[int]] = {}  # (sysid, compid) -> link indexes
        for link in self.links:
            persona.schedule_for(link.name, link.profile)

    def receive(self, t_s: float) -> int:
        """Serve every message waiting on every link; returns how many were read."""
        n = 0
        for i, link in enumerate(self.links):
            for msg in link.poll():
                n += 1
                if self.persona.silent(t_s):
                    continue  # rebooting: nobody hears it
                if len(self.links) > 1:
                    self._forward(i, msg)
                try:
                    self._route(t_s, msg, link)
                except Exception:  # one bad message must not stop the vehicle
                    self.handler_errors += 1
                    log.exception("error serving %s from %d/%d", msg.get_type(),
                                  msg.get_srcSystem(), msg.get_srcComponent())
        self.handled += n
        return n

    def _forward(self, i: int, msg: Message) -> None:
        """Pass another component's message on to the other links, as ArduPilot routes
        (libraries/GCS_MAVLink/MAVLink_routing.cpp): learn on which link each (sysid, compid) is
        heard; HEARTBEAT goes to every other link where that sender is not heard; a message
        without a target system (or target 0) to every other link where anyone is heard; a
        targeted one to the links where its target is heard; one only for our own components
        nowhere."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src[0] == 0:
            return
        self._routes.setdefault(src, set()).add(i)
        others = range(len(self.links))
        if msg.get_type() == "HEARTBEAT":
            dests = {j for j in others if j != i and j not in self._routes[src]}
        else:
            tsys = getattr(msg, "target_system", 0)
            tcomp = getattr(msg, "target_component", 0)
            ours = {AUTOPILOT_COMPID} | ({self.camera.compid} if self.camera else set())
            if tsys == self.sysid and tcomp in ours:
                return
            dests = {j for (s, c), links in self._routes.items() for j in links
                     if tsys == 0 or (s == tsys and (tcomp == 0 or c == tcomp))}
            dests.discard(i)
        buf = bytes(msg.get_msgbuf())
        for j in sorted(dests):
            self.links[j].send_raw(buf)

    def _route(self, t_s: float, msg: Message, link: Link) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" or kind.startswith("UNKNOWN"):
            return
        target_sys = getattr(msg, "target_system", 0)
        target_comp = getattr(msg, "target_component", 0)
        if target_sys not in (0, self.sysid):
            return
        camera = self.camera
        if camera is not None and (
            target_comp == camera.compid
            or (target_comp == 0 and kind in ("COMMAND_LONG", "COMMAND_INT")
                and is_camera_command(msg))
        ):
            camera.handle(t_s, msg, lambda m: link.send(m, camera.compid))
            return
        if target_comp not in (0, AUTOPILOT_COMPID):
            return
        self.persona.handle(t_s, msg, lambda m: link.send(m, AUTOPILOT_COMPID), link.name)

    def emit(self, t_s: float) -> None:
        """Heartbeats, STATUSTEXT and due telemetry at simulated time ``t_s``."""
        persona = self.persona
        persona.step_faults(t_s)
        if persona.silent(t_s):
            persona.pop_broadcasts(t_s)  # what it would have said is lost with the reboot
            return
        state = persona.heartbeat_fields()
        changed = state != self._last_state and persona.stack.heartbeat_on_change
        if t_s >= self._next_heartbeat_s or changed:
            self._broadcast(persona.heartbeat(), AUTOPILOT_COMPID)
            if self.camera is not None and t_s >= self._next_heartbeat_s:
                self._broadcast(self.camera.heartbeat(), self.camera.compid)
            if t_s >= self._next_heartbeat_s:
                nxt = self._next_heartbeat_s + HEARTBEAT_PERIOD_S
                self._next_heartbeat_s = nxt if nxt > t_s else t_s + HEARTBEAT_PERIOD_S
            self._last_state = state
        for m in persona.pop_broadcasts(t_s):
            self._broadcast(m, AUTOPILOT_COMPID)
        built: dict[int, Message | None] = {}
        tel = None
        for link in self.links:
            due = persona.schedule_for(link.name, link.profile).due(t_s)
            if not due:
                continue
            if tel is None:
                tel = persona.ap.telemetry()
            for msg_id in due:
                if msg_id not in built:
                    built[msg_id] = persona.stream_message(msg_id, t_s, tel)
                m = built[msg_id]
                if m is not None:
                    link.send(m, AUTOPILOT_COMPID)

    def _broadcast(self, msg: mavlink2.MAVLink_message, compid: int) -> None:
        for link in self.links:
            link.send(msg, compid)

    def close(self) -> None:
        for link in self.links:
            link.close()
