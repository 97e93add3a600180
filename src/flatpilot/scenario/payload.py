"""The ``[payload]`` table of a scenario made into the pair's parameters, checked before any work.

A scenario with a ``[payload]`` table (:class:`flatpilot.scenario.schema.PayloadSpec`) describes a
quadrotor carrying a point load on a cable. :func:`build_payload` turns the table and the scenario's
vehicle into :class:`flatpilot.vehicles.payload.PayloadParams` and the load's sphere, refusing (with
:class:`flatpilot.errors.InvalidInput` naming the table and key) a load the rotors cannot lift.

Examples
--------
>>> from flatpilot.scenario.schema import parse_scenario
>>> s = parse_scenario('[mission]\\nstart = [0, 0, 1]\\ngoal = [1, 0, 1]\\n'
...                    '[vehicle]\\npreset = "hummingbird"\\n'
...                    '[payload]\\nmass = 0.1\\ncable_length = 0.8', source="x.toml")
>>> params = build_payload(s)
>>> params.load_mass, params.cable_length, s.payload.controller
(0.1, 0.8, 'cable')
"""

from __future__ import annotations

from flatpilot.errors import InvalidInput

__all__ = ["build_payload"]


def build_payload(scenario):
    """The :class:`~flatpilot.vehicles.payload.PayloadParams` of a scenario's vehicle and ``[payload]``.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario with a ``payload`` table.

    Returns
    -------
    PayloadParams
        The pair (quadrotor preset with overrides, load mass, cable length, load radius).

    Raises
    ------
    InvalidInput
        When the scenario has no ``[payload]`` table, or the quadrotor and the load weigh more
        than the rotors lift (naming the scenario file and ``[payload] mass``).
    """
    from flatpilot.scenario.pipeline import build_vehicle
    from flatpilot.vehicles.payload import PayloadParams

    spec = scenario.payload
    if spec is None:
        raise InvalidInput(f"{scenario.source}: expected a [payload] table")
    quad, _ = build_vehicle(scenario.vehicle)
    lift = 4.0 * quad.rotor_thrust_max
    weight = (quad.mass + spec.mass) * quad.gravity
    if weight >= lift:
        raise InvalidInput(f"{scenario.source}: [payload] mass: the quadrotor and a {spec.mass:g} kg load weigh "
                           f"{weight:.4g} N, more than the rotors of {quad.name!r} lift ({lift:.4g} N)")
    return PayloadParams(quad, load_mass=spec.mass, cable_length=spec.cable_length, load_radius=spec.load_radius)
