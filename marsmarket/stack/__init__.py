"""The rover stack: behaviour (skills on a pymunk world), executive, planning, mission control."""

from marsmarket.stack.mission import MissionReport, execute_mission, plan_and_execute
from marsmarket.stack.options import MissionOptions, parse_blackout, parse_kill, parse_stuck

__all__ = [
    "MissionOptions",
    "MissionReport",
    "execute_mission",
    "parse_blackout",
    "parse_kill",
    "parse_stuck",
    "plan_and_execute",
]
