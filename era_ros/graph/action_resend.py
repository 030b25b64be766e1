"""An actor's answer to a turn, sent again until the driver's next observation shows it was taken.

An action is one reliable message, yet a reader with keep-last history drops its oldest unread sample when
a flood of other actions fills it (a storm of stale ones, a misbehaving node on the same topic), and
nothing would send the lost answer again: the episode would wait forever. Drivers ignore an action whose
turn is past and the reward node and bag readers keep the first answer per turn (docs/interfaces.md), so a
repeat costs one "stale action" log line at most.
"""
from __future__ import annotations

import time

from rclpy.node import Node
from rclpy.publisher import Publisher

RESEND_S = 5.0   # long enough that a robot's slow step is rarely repeated, short enough to unstall a turn soon


class ActionResender:
    def __init__(self, node: Node, publisher: Publisher, period_s: float):
        self.publisher, self.period_s = publisher, period_s
        self.last = None        # the action message of the turn still waiting for its answer
        self.sent_at = 0.0
        self.resent = 0         # repeats in all (a test and a log line read it)
        if period_s > 0:
            node.create_timer(period_s / 2, self._tick)

    def publish(self, msg) -> None:
        self.last, self.sent_at = msg, time.monotonic()
        self.publisher.publish(msg)

    def observed(self, episode_id: str, step: int) -> None:
        """A later turn of the episode, or another episode, means the last action needs no repeat."""
        if self.last is not None and (episode_id != self.last.episode_id or step > self.last.step):
            self.last = None

    def _tick(self) -> None:
        if self.last is not None and time.monotonic() - self.sent_at >= self.period_s:
            self.resent += 1
            self.publish(self.last)
