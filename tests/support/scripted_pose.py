"""TEST-ONLY pose source: a scripted disc object for endpoints without a scene (the Franka bridge on
franky-sim, which simulates the arm and nothing else). Not a physics model, never for hardware.

The disc (radius ``radius_m``, on the table, in the table frame) stands still until the pusher tip
touches it, and is then pushed kinematically: while the tip (a disc of ``pusher_radius_m``, below the
object's ``height_m``) overlaps it, the object is translated along the line from the tip to its centre
until they just touch. No rotation, no sliding, no friction: a push through the centre moves it
straight. Its pose is published as ``ObjectPose(source="truth", tag_id=-1)`` on the perception pose
key at ``rate_hz``, stamped with the wall clock (the service's clock when it runs in wall-clock mode).
"""

from __future__ import annotations

import math
import threading
import time

from unopush.protocol import EeState, Keys, ObjectPose, decode
from unopush.transport.session import ZenohConfig, open_session


class ScriptedDisc:
    def __init__(self, endpoint: str, keys: Keys, xy: tuple[float, float], *, radius_m: float,
                 pusher_radius_m: float, height_m: float, object_name: str, rate_hz: float = 30.0):
        self.keys = keys
        self.radius_m = radius_m
        self.pusher_radius_m = pusher_radius_m
        self.height_m = height_m
        self.object_name = object_name
        self.period_s = 1.0 / rate_hz
        self.lock = threading.Lock()
        self.xy = list(xy)
        self.contacts = 0          # ee/state samples that pushed the disc
        self.session = open_session(ZenohConfig(connect=endpoint))
        self.publisher = self.session.declare_publisher(keys.object_pose)
        self.subscriber = self.session.declare_subscriber(keys.ee_state, self._on_state)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._publish_loop, name="scripted-disc", daemon=True)

    def start(self) -> ScriptedDisc:
        self._thread.start()
        return self

    def pose(self) -> tuple[float, float]:
        with self.lock:
            return self.xy[0], self.xy[1]

    def _on_state(self, sample) -> None:
        state = decode(EeState, sample.payload.to_bytes())
        tip_x, tip_y, tip_z = state.position
        if tip_z >= self.height_m:  # lifted over the object: no contact
            return
        with self.lock:
            dx, dy = self.xy[0] - tip_x, self.xy[1] - tip_y
            distance = math.hypot(dx, dy)
            touch = self.radius_m + self.pusher_radius_m
            if 1e-9 < distance < touch:
                push = (touch - distance) / distance
                self.xy[0] += dx * push
                self.xy[1] += dy * push
                self.contacts += 1

    def _publish_loop(self) -> None:
        seq = 0
        while not self._stop.wait(self.period_s):
            x, y = self.pose()
            now = time.time()
            pose = ObjectPose(seq=seq, stamp_s=now, publish_wall_s=now, x=x, y=y, theta=0.0,
                              object=self.object_name, source="truth")
            self.publisher.put(pose.to_bytes())
            seq += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.subscriber.undeclare()
        self.publisher.undeclare()
        self.session.close()
