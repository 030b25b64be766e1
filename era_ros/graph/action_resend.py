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
        self.publisher, self.period_s, self.logger = publisher, period_s, node.get_logger()
        self.last = None        # the action message of the turn still waiting for its answer
        self.sent_at = 0.0
        self.repeats = 0        # of that action
        self.resent = 0         # repeats in all
        if period_s > 0:
            node.create_timer(period_s / 2, self._tick)

    def publish(self, msg) -> None:
        if msg is not self.last:
            self.repeats = 0
        self.last, self.sent_at = msg, time.monotonic()
        self.publisher.publish(msg)

    def observed(self, episode_id: str, step: int) -> None:
        """A later turn of the episode, or another episode, means the last action needs no repeat."""
        if self.last is not None and (episode_id != self.last.episode_id or step > self.last.step):
            self.last = None

    def _tick(self) -> None:
        if self.last is not None and time.monotonic() - self.sent_at >= self.period_s:
            if self.repeats == 0:   # once per turn: a slow robot's long step must not log a line every period
                self.logger.info(f"no next observation {self.period_s:g} s after the action of "
                                 f"{self.last.episode_id}/{self.last.step}: sending it again until one comes")
            self.repeats += 1
            self.resent += 1
            self.publish(self.last)
