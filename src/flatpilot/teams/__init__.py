"""Several quadrotors at once: mixed-integer trajectory generation around polyhedral obstacles and each other.

After Mellinger, Kushleyev & Kumar, "Mixed-integer quadratic program trajectory generation for
heterogeneous quadrotor teams" (ICRA 2012). Each robot is an axis-aligned box; each obstacle a
convex polyhedron known by its faces. On every time step a binary per robot, obstacle and face
switches that face's separating inequality off (big-M from the robot's reachable box), and at
least one face must separate; every pair of robots keeps one of six separating half-spaces. The crackle (fifth
derivative) is piecewise constant, so the trajectories are piecewise quintics continuous up to
snap (what SE(3) control feeds forward), with an exact snap cost.

- :class:`TeamRobot`, :class:`TeamProblem` (validated before any solve), :class:`ConvexPolyhedron`;
- :func:`plan_team` -> :class:`TeamPlan` with a :class:`TeamStatus`: MIQP by SCIP (PySCIPOpt) or
  MILP with an L1 cost by HiGHS, time limit, MIP gap, refinement between the samples;
- :func:`team_scenario` (window swap, cluttered field), :func:`fly_team` (one batched simulation),
  :func:`team_scene` (the viewer's scene dictionary); :func:`prioritized_start`, a warm start;
  :func:`robot_cost_floors`, each robot's cost alone, a lower bound that lifts the relaxation.

Swarms of dozens (Hönig et al., IEEE T-RO 2018): robots as ellipsoids elongated in z,
:func:`swarm_problem` / :class:`SwarmProblem` (checked before any search), :func:`plan_swarm`
(ECBS on the occupancy grid with a stated suboptimality bound, minimum snap in safe corridors
and separating half-spaces, an exact continuous-time check) -> :class:`SwarmPlan`,
:func:`fly_swarm` (all robots in one batched simulation), :func:`swarm_scene`.

Examples
--------
>>> from flatpilot.teams import team_scenario, plan_team
>>> problem = team_scenario("window_swap", n_robots=2, n_steps=8)
>>> plan = plan_team(problem, solver="highs", time_limit=30)
>>> bool(plan), len(plan.trajectories)
(True, 2)
"""

from flatpilot.teams.checking import Violation, find_violations, separations
from flatpilot.teams.flight import SwarmFlight, TeamFlight, fly_swarm, fly_team
from flatpilot.teams.formulation import MixedIntegerProgram, Samples, build_program, default_samples
from flatpilot.teams.planner import TeamPlan, plan_team, prioritized_start, robot_cost_floors
from flatpilot.teams.polyhedra import ConvexPolyhedron, as_polyhedra
from flatpilot.teams.problem import DEFAULT_HALF_SIZE, TeamProblem, TeamRobot
from flatpilot.teams.scenarios import team_scenario, team_scenario_names
from flatpilot.teams.scene import swarm_scene, team_scene
from flatpilot.teams.solvers import SOLVERS, SolverOutcome, TeamStatus, solve_program
from flatpilot.teams.swarm import SwarmProblem, swarm_problem
from flatpilot.teams.swarm_planner import SwarmPlan, SwarmStatus, plan_swarm

__all__ = [
    "ConvexPolyhedron", "DEFAULT_HALF_SIZE", "MixedIntegerProgram", "SOLVERS", "Samples", "SolverOutcome",
    "TeamFlight", "TeamPlan", "TeamProblem", "TeamRobot", "TeamStatus", "Violation",
    "as_polyhedra", "build_program", "default_samples", "find_violations", "fly_team", "plan_team",
    "separations", "solve_program", "team_scenario", "team_scenario_names", "team_scene",
    "SwarmFlight", "SwarmPlan", "SwarmProblem", "SwarmStatus", "fly_swarm", "plan_swarm", "prioritized_start",
    "robot_cost_floors", "swarm_problem", "swarm_scene",
]
