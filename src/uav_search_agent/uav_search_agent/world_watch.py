"""Whether the world is still there, from an agent's side (ROS-free).

The world begins a step every period (realtime) or once the UAVs' inputs are in
(lockstep; at most its control_timeout per step), and each step's observation
reaches every UAV; while it runs it also republishes its MissionState every
second with a newer ``beat`` (the heartbeat), so a long lockstep step (a stalled
UAV) is not silence. An agent therefore leaves, with a one-line reason, when

- it has taken no new observation and no newer heartbeat for
  ``world_silence_timeout`` s during the mission (the world was killed or hangs);
  a heartbeat counts only if its beat is newer than every one taken before, so
  a replayed one (genuine, signed) never prolongs the world's life;
- before its first observation, no world has been on the graph for that long
  (started after the mission ended, or without a world); a world on the graph
  that waits for the fleet to come up keeps it;
- the only MissionState heard for ``world_silence_timeout`` s is of another
  mission (its keystore is not this mission's): exit code 2, a set-up error.
  That MissionState is unverifiable, so anybody could send one: it only names
  the reason this agent leaves when it would leave anyway (no verified world
  for the whole timeout); it never makes an agent with a genuine world leave.

Time in which this process itself did not run (SIGSTOP, a starved machine: two
checks more than ``SUSPENDED_GAP`` apart) is nobody's silence and not counted.
"""
from typing import NamedTuple

SUSPENDED_GAP = 1.0      # s between two checks beyond which this process was held


class Leave(NamedTuple):
    code: int
    reason: str


class WorldWatch:
    def __init__(self, timeout, mission_id, now):
        self.timeout, self.mission_id = timeout, mission_id
        self.t_heard = self.t_checked = now
        self.step = None
        self.beat = -1                 # the newest heartbeat taken
        self.foreign = None            # (mission id, time first heard) of another mission's MissionState

    def foreign_mission(self, mission_id, now):
        """A MissionState naming another mission (unverifiable with this keystore) arrived."""
        if mission_id != self.mission_id and self.foreign is None:
            self.foreign = (mission_id, now)

    def heartbeat(self, beat, now):
        """A verified MissionState of this mission with heartbeat count ``beat`` arrived."""
        if beat > self.beat:
            self.beat, self.t_heard = beat, now

    def check(self, now, step, world_waiting, mission_checked):
        """None while the world is there, else a Leave. ``step``: the last step
        observed (None before the first); ``world_waiting``: a world is on the
        graph; ``mission_checked``: this mission's MissionState was verified."""
        if now - self.t_checked > SUSPENDED_GAP:
            self.t_heard += now - self.t_checked
        self.t_checked = now
        if step != self.step or (step is None and world_waiting):
            self.step, self.t_heard = step, now
        if self.foreign and not mission_checked and now - self.foreign[1] > self.timeout:
            return Leave(2, f"this UAV's keystore is of mission {self.mission_id}, the world's mission is "
                            f"{self.foreign[0]}: start it with the mission's keystore (docs/security.md)")
        if now - self.t_heard <= self.timeout:
            return None
        if step is None:
            return Leave(1, f"no world on the graph for {self.timeout:g} s (world_silence_timeout): the mission "
                            "is over or was never started; exiting")
        return Leave(1, f"no observation from the world for {self.timeout:g} s (world_silence_timeout) since "
                        f"step {step}, nor a heartbeat: the world is gone; exiting")
