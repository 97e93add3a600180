"""The table of bad inputs: scenario variants, the files they reference, and what each must say.

A scenario case is ``(id, changes, fragment, error)``: ``changes`` maps a table (``""`` for the
top level, ``"vehicle.overrides"`` for a sub-table) to keys and values to set (``DROP`` deletes
a key); ``fragment`` must appear in the one-line message; ``error`` is the exception the library
raises (the command line answers every one of them with exit 2).
"""

from __future__ import annotations

import json

from flatpilot.errors import FileFormatError, InvalidInput

DROP = object()

#: The user's file in the workspace that no failing command may touch.
SENTINEL = "thesis.tex"

#: A valid quadrotor scenario (the window world) the cases start from.
BASE = {
    "": {"name": "case", "description": "a bad-input case"},
    "world": {"builtin": "window"},
    "vehicle": {"preset": "crazyflie", "radius": 0.1},
    "mission": {"start": [1.5, 3.0, 1.0], "goal": [8.5, 3.0, 1.0]},
    "planner": {"resolution": 0.1, "safety_margin": 0.05},
    "controller": {"kind": "se3"},
}

#: A valid ground-robot scenario (the warehouse map).
GROUND = {
    "": {"name": "ground", "robot": "unicycle"},
    "world": {"builtin": "warehouse"},
    "mission": {"start": [1.0, 5.0, 0.0], "goal": [15.2, 6.5, 0.0]},
}

#: A valid payload scenario: a load carried over a low wall (a window scenario adds [payload.window]).
PAYLOAD = {
    "": {"name": "payload-case"},
    "world": {"bounds": [0, 6, 0, 4, 0, 3], "boxes": [[2.5, 3.0, 0.0, 4.0, 0.0, 1.0]]},
    "vehicle": {"preset": "hummingbird", "radius": 0.2},
    "mission": {"start": [1.0, 2.0, 1.0], "goal": [5.0, 2.0, 1.0], "landing_tolerance": 0.05},
    "payload": {"mass": 0.1, "cable_length": 0.5, "load_radius": 0.05},
}
#: The changes that make PAYLOAD a window mission: the room alone, a wall at x = 3 m with an opening.
WINDOW = {"world": {"boxes": DROP}, "payload.window": {"opening_lower": [1.4, 0.8], "opening_upper": [2.6, 1.8],
                                                          "wall_x": 3.0}}


def _window(**window):
    """WINDOW with the ``[payload.window]`` keys changed."""
    return {**WINDOW, "payload.window": {**WINDOW["payload.window"], **window}}


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and v != v:
        return "nan"
    if isinstance(v, float) and v in (float("inf"), float("-inf")):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, str):
        return json.dumps(v)
    return repr(v)


def scenario_text(changes: dict, base: dict = BASE) -> str:
    """TOML of ``base`` with ``changes`` applied (tables in order, sub-tables after their parent)."""
    tables = {name: dict(keys) for name, keys in base.items()}
    for table, keys in changes.items():
        target = tables.setdefault(table, {})
        for key, value in keys.items():
            if value is DROP:
                target.pop(key, None)
            else:
                target[key] = value
    lines = [f"{k} = {_value(v)}" for k, v in tables.pop("", {}).items()]
    for name in sorted(tables, key=lambda n: (n.split(".")[0] not in BASE, n)):
        lines += ["", f"[{name}]"] + [f"{k} = {_value(v)}" for k, v in tables[name].items()]
    return "\n".join(lines) + "\n"


# (id, changes, fragment, error)
SCENARIOS = [
    # top level: the report name is a path component
    ("name-parent", {"": {"name": "../escaped"}}, "name: '../escaped'", InvalidInput),
    ("name-empty", {"": {"name": ""}}, "name: '' is empty", InvalidInput),
    ("name-dot", {"": {"name": "."}}, "name: '.'", InvalidInput),
    ("name-dotdot", {"": {"name": ".."}}, "name: '..'", InvalidInput),
    ("name-absolute", {"": {"name": "/tmp/elsewhere"}}, "name: '/tmp/elsewhere'", InvalidInput),
    ("name-slash", {"": {"name": "a/b"}}, "name: 'a/b'", InvalidInput),
    ("name-backslash", {"": {"name": "a\\b"}}, "name: 'a\\\\b'", InvalidInput),
    ("name-hidden", {"": {"name": ".hidden"}}, "name: '.hidden'", InvalidInput),
    ("name-spaces", {"": {"name": " padded "}}, "name: ' padded '", InvalidInput),
    ("name-long", {"": {"name": "x" * 101}}, "longer than 100", InvalidInput),
    ("name-control", {"": {"name": "a\tb"}}, "name: 'a\\tb'", InvalidInput),
    ("name-number", {"": {"name": 5}}, "name: expected a string", InvalidInput),
    ("description-number", {"": {"description": 3}}, "description: expected a string", InvalidInput),
    ("robot-unknown", {"": {"robot": "boat"}}, "robot: expected one of", InvalidInput),
    ("seed-negative", {"": {"seed": -1}}, "seed: expected a non-negative", InvalidInput),
    ("seed-float", {"": {"seed": 1.5}}, "seed: expected an integer", InvalidInput),
    ("seed-string", {"": {"seed": "x"}}, "seed: expected a number", InvalidInput),
    ("top-unknown", {"": {"colour": "red"}}, "unknown key 'colour'", InvalidInput),
    ("table-unknown", {"weather": {"rain": 1}}, "unknown key 'weather'", InvalidInput),
    # [world]
    ("world-builtin-unknown", {"world": {"builtin": "atlantis"}}, "atlantis", InvalidInput),
    ("world-builtin-number", {"world": {"builtin": 3}}, "[world] builtin: expected a string", InvalidInput),
    ("world-file-missing", {"world": {"builtin": DROP, "file": "nope.json"}}, "nope.json: no such world file", FileFormatError),
    ("world-file-folder", {"world": {"builtin": DROP, "file": "folder.json"}}, "folder.json: is a folder", FileFormatError),
    ("world-file-latin1", {"world": {"builtin": DROP, "file": "latin1.json"}}, "latin1.json:1: not UTF-8", FileFormatError),
    ("world-file-binary", {"world": {"builtin": DROP, "file": "binary.json"}}, "binary.json:2: not UTF-8", FileFormatError),
    ("world-file-bad-json", {"world": {"builtin": DROP, "file": "broken.json"}}, "broken.json:2: expected valid JSON", FileFormatError),
    ("world-file-not-world", {"world": {"builtin": DROP, "file": "list.json"}}, "list.json:1: expected a JSON object", FileFormatError),
    ("world-file-no-keys", {"world": {"builtin": DROP, "file": "empty.json"}}, "empty.json: expected RotorPy keys", FileFormatError),
    ("world-file-inverted-block", {"world": {"builtin": DROP, "file": "inverted.json"}}, "inverted.json: blocks[0]", FileFormatError),
    ("world-file-bad-toml", {"world": {"builtin": DROP, "file": "broken.toml"}}, "broken.toml: expected valid TOML", FileFormatError),
    ("world-file-latin1-toml", {"world": {"builtin": DROP, "file": "latin1.toml"}}, "latin1.toml:2: not UTF-8", FileFormatError),
    ("world-file-no-start", {"world": {"builtin": DROP, "file": "room.json"}, "mission": {"start": DROP}},
     "mission.start: missing, and the world file", InvalidInput),
    ("world-two-sources", {"world": {"file": "room.json"}}, "give one of builtin, file, map or bounds", InvalidInput),
    ("world-bounds-inverted", {"world": {"builtin": DROP, "bounds": [10, 0, 0, 6, 0, 4]}},
     "[world] bounds: xmin must be below xmax", InvalidInput),
    ("world-bounds-flat", {"world": {"builtin": DROP, "bounds": [0, 10, 0, 6, 4, 4]}},
     "[world] bounds: zmin must be below zmax", InvalidInput),
    ("world-bounds-short", {"world": {"builtin": DROP, "bounds": [0, 10, 0, 6, 0]}}, "[world] bounds: expected a list of 6", InvalidInput),
    ("world-bounds-nan", {"world": {"builtin": DROP, "bounds": [0, 10, 0, float("nan"), 0, 4]}}, "bounds[3]: expected a finite", InvalidInput),
    ("world-boxes-no-bounds", {"world": {"builtin": DROP, "boxes": [[1, 2, 1, 2, 0, 1]]}}, "inline obstacles need bounds", InvalidInput),
    ("world-box-inverted", {"world": {"builtin": DROP, "bounds": [0, 10, 0, 6, 0, 4], "boxes": [[2, 1, 1, 2, 0, 1]]}},
     "[world] boxes[0]: xmin must be below xmax", InvalidInput),
    ("world-boxes-not-list", {"world": {"builtin": DROP, "bounds": [0, 10, 0, 6, 0, 4], "boxes": 3}}, "[world] boxes: expected a list", InvalidInput),
    ("world-polytope-flat", {"world": {"builtin": DROP, "bounds": [0, 10, 0, 6, 0, 4],
                                       "polytopes": [[[4, 0, 0], [5, 0, 0], [4, 4, 0], [5, 4, 0]]]}},
     "world.polytopes[0]: not a solid convex hull", InvalidInput),
    ("world-polytope-short", {"world": {"builtin": DROP, "bounds": [0, 10, 0, 6, 0, 4], "polytopes": [[[4, 0, 0]]]}},
     "[world] polytopes: expected a list of vertex lists", InvalidInput),
    ("world-map-resolution", {"world": {"map_resolution": -1.0}}, "[world] map_resolution: expected a positive", InvalidInput),
    ("world-seed", {"world": {"seed": -2}}, "[world] seed: expected a non-negative", InvalidInput),
    ("world-unknown", {"world": {"size": 3}}, "[world] unknown key 'size'", InvalidInput),
    # [vehicle]
    ("vehicle-preset-unknown", {"vehicle": {"preset": "zeppelin"}}, "zeppelin", InvalidInput),
    ("vehicle-override-typo", {"vehicle.overrides": {"masss": 0.05}}, "[vehicle] overrides.masss: unknown vehicle parameter; expected one of", InvalidInput),
    ("vehicle-override-string", {"vehicle.overrides": {"mass": "heavy"}}, "[vehicle] overrides.mass: expected a number", InvalidInput),
    ("vehicle-override-negative", {"vehicle.overrides": {"mass": -1.0}}, "mass", InvalidInput),
    ("vehicle-override-bool", {"vehicle.overrides": {"arm_length": True}}, "[vehicle] overrides.arm_length: expected a number", InvalidInput),
    ("vehicle-override-inf", {"vehicle.overrides": {"mass": float("inf")}}, "[vehicle] overrides.mass: expected a finite", InvalidInput),
    ("vehicle-overrides-not-table", {"vehicle": {"overrides": 3}}, "[vehicle] overrides: expected a table", InvalidInput),
    ("vehicle-radius-negative", {"vehicle": {"radius": -0.1}}, "[vehicle] radius: expected a positive", InvalidInput),
    ("vehicle-radius-string", {"vehicle": {"radius": "small"}}, "[vehicle] radius: expected a number", InvalidInput),
    ("vehicle-motor-dynamics", {"vehicle": {"motor_dynamics": 1}}, "[vehicle] motor_dynamics: expected true or false", InvalidInput),
    ("vehicle-unknown", {"vehicle": {"colour": "red"}}, "[vehicle] unknown key 'colour'", InvalidInput),
    # [mission]
    ("mission-start-short", {"mission": {"start": [1.5, 3.0]}}, "[mission] start: expected a list of 3", InvalidInput),
    ("mission-start-missing", {"mission": {"start": DROP}}, "[mission] start: missing", InvalidInput),
    ("mission-goal-missing", {"mission": {"goal": DROP}}, "[mission] goal: missing", InvalidInput),
    ("mission-goal-string", {"mission": {"goal": "there"}}, "[mission] goal: expected a list of 3", InvalidInput),
    ("mission-start-is-goal", {"mission": {"goal": [1.5, 3.0, 1.0]}}, "mission.goal: [1.5, 3.0, 1.0] is the same point as mission.start", InvalidInput),
    ("mission-waypoint-repeats", {"mission": {"waypoints": [[1.5, 3.0, 1.0]]}}, "mission.waypoints[0]: [1.5, 3.0, 1.0] is the same point", InvalidInput),
    ("mission-start-in-wall", {"mission": {"start": [5.0, 1.0, 1.0]}}, "mission.start: [5.0, 1.0, 1.0] is inside an obstacle", InvalidInput),
    ("mission-goal-in-wall", {"mission": {"goal": [5.0, 5.0, 1.0]}}, "mission.goal: [5.0, 5.0, 1.0] is inside an obstacle", InvalidInput),
    ("mission-start-outside", {"mission": {"start": [-1.0, 3.0, 1.0]}}, "mission.start: [-1.0, 3.0, 1.0] is outside the world bounds", InvalidInput),
    ("mission-goal-outside", {"mission": {"goal": [8.5, 3.0, 9.0]}}, "mission.goal: [8.5, 3.0, 9.0] is outside the world bounds", InvalidInput),
    ("mission-start-near-wall", {"mission": {"start": [4.75, 1.0, 1.0]}}, "mission.start: [4.75, 1.0, 1.0] is too close to an obstacle for the search", InvalidInput),
    ("mission-goal-near-bounds", {"mission": {"goal": [9.85, 3.0, 1.0]}}, "mission.goal: [9.85, 3.0, 1.0] is too close to the world bounds", InvalidInput),
    ("mission-start-near-floor", {"mission": {"start": [1.5, 3.0, 0.1]}}, "mission.start: [1.5, 3.0, 0.1] is too close to the world bounds", InvalidInput),
    ("mission-near-wall-rrt", {"mission": {"start": [4.78, 1.0, 1.0]}, "planner": {"algorithm": "rrtstar"}},
     "mission.start: [4.78, 1.0, 1.0] is too close to an obstacle", InvalidInput),
    ("mission-waypoint-in-wall", {"mission": {"waypoints": [[5.0, 1.0, 1.0]]}}, "mission.waypoints[0]: [5.0, 1.0, 1.0] is inside an obstacle", InvalidInput),
    ("mission-waypoints-not-list", {"mission": {"waypoints": 3}}, "[mission] waypoints: expected a list", InvalidInput),
    ("mission-waypoint-short", {"mission": {"waypoints": [[1, 2]]}}, "[mission] waypoints[0]: expected a list of 3", InvalidInput),
    ("mission-land-in-mid-air", {"mission": {"land": True}}, "mission.goal: [8.5, 3.0, 1.0] is in mid-air, but land = true", InvalidInput),
    ("mission-land-number", {"mission": {"land": 1}}, "[mission] land: expected true or false", InvalidInput),
    ("mission-landing-height", {"mission": {"landing_height": -0.1}}, "[mission] landing_height: expected a non-negative", InvalidInput),
    ("mission-landing-tolerance", {"mission": {"landing_tolerance": 0.0}}, "[mission] landing_tolerance: expected a positive", InvalidInput),
    ("mission-yaw-string", {"mission": {"yaw": "north"}}, "[mission] yaw: expected a number", InvalidInput),
    ("mission-unknown", {"mission": {"speed": 3}}, "[mission] unknown key 'speed'", InvalidInput),
    # [planner]
    ("planner-algorithm", {"planner": {"algorithm": "bfs"}}, "[planner] algorithm: expected one of", InvalidInput),
    ("planner-resolution-zero", {"planner": {"resolution": 0.0}}, "[planner] resolution: expected a positive", InvalidInput),
    ("planner-resolution-negative", {"planner": {"resolution": -0.1}}, "[planner] resolution: expected a positive", InvalidInput),
    ("planner-resolution-memory", {"planner": {"resolution": 0.0005}}, "[planner] resolution: the search grid needs about", InvalidInput),
    ("planner-margin-negative", {"planner": {"safety_margin": -0.1}}, "[planner] safety_margin: expected a non-negative", InvalidInput),
    ("planner-iterations-zero", {"planner": {"max_iterations": 0}}, "[planner] max_iterations: expected a positive", InvalidInput),
    ("planner-iterations-float", {"planner": {"max_iterations": 1.5}}, "[planner] max_iterations: expected an integer", InvalidInput),
    ("planner-approach-zero", {"planner": {"approach_height": 0.0}}, "[planner] approach_height: expected a positive", InvalidInput),
    ("planner-jps-3d", {"planner": {"algorithm": "jps"}}, "planner.algorithm: jps searches 2-D grids", InvalidInput),
    ("planner-unknown", {"planner": {"heuristic": "manhattan"}}, "[planner] unknown key 'heuristic'", InvalidInput),
    # [trajectory]
    ("trajectory-order-zero", {"trajectory": {"order": 0}}, "[trajectory] order: expected a positive", InvalidInput),
    ("trajectory-order-float", {"trajectory": {"order": 2.5}}, "[trajectory] order: expected an integer", InvalidInput),
    ("trajectory-allocation", {"trajectory": {"time_allocation": "fast"}}, "[trajectory] time_allocation: expected one of", InvalidInput),
    ("trajectory-vmax-zero", {"trajectory": {"v_max": 0.0}}, "[trajectory] v_max: expected a positive", InvalidInput),
    ("trajectory-amax-negative", {"trajectory": {"a_max": -1.0}}, "[trajectory] a_max: expected a positive", InvalidInput),
    ("trajectory-yaw-mode", {"trajectory": {"yaw": "spin"}}, "[trajectory] yaw: expected one of", InvalidInput),
    ("trajectory-repairs-zero", {"trajectory": {"max_repair_rounds": 0}}, "[trajectory] max_repair_rounds: expected a positive", InvalidInput),
    ("trajectory-tilt-string", {"trajectory": {"max_tilt": "steep"}}, "[trajectory] max_tilt: expected a number", InvalidInput),
    ("trajectory-unknown", {"trajectory": {"jerk": 1.0}}, "[trajectory] unknown key 'jerk'", InvalidInput),
    # [controller]
    ("controller-kind", {"controller": {"kind": "pid"}}, "[controller] kind: expected one of", InvalidInput),
    ("controller-gain-string", {"controller.gains": {"k_x": "big"}}, "[controller] gains.k_x: expected a number or a list of numbers", InvalidInput),
    ("controller-gain-bool", {"controller.gains": {"k_x": True}}, "[controller] gains.k_x: expected a number", InvalidInput),
    ("controller-gain-mixed-list", {"controller.gains": {"k_x": [1.0, "a"]}}, "[controller] gains.k_x: expected a number", InvalidInput),
    ("controller-gain-empty-list", {"controller.gains": {"k_x": []}}, "[controller] gains.k_x: expected a number", InvalidInput),
    ("controller-gain-nan", {"controller.gains": {"k_x": float("nan")}}, "[controller] gains.k_x: expected a finite", InvalidInput),
    ("controller-gain-unknown", {"controller.gains": {"kq": 1.0}}, "controller.gains: unknown gain 'kq'", InvalidInput),
    ("controller-gain-negative", {"controller.gains": {"k_x": -1.0}}, "controller.gains: ", InvalidInput),
    ("controller-gain-size", {"controller.gains": {"k_x": [1.0, 2.0]}}, "controller.gains: ", InvalidInput),
    ("controller-gains-not-table", {"controller": {"gains": 3}}, "[controller] gains: expected a table", InvalidInput),
    ("gains-file-missing", {"controller": {"gains_file": "none.toml"}}, "none.toml: no such gains file", FileFormatError),
    ("gains-file-folder", {"controller": {"gains_file": "folder.json"}}, "folder.json: is a folder, expected a gains file", FileFormatError),
    ("gains-file-corrupt", {"controller": {"gains_file": "corrupt_gains.toml"}}, "corrupt_gains.toml: not valid TOML (Invalid value (at line 2", FileFormatError),
    ("gains-file-latin1", {"controller": {"gains_file": "latin1_gains.toml"}}, "latin1_gains.toml:1: not UTF-8", FileFormatError),
    ("gains-file-format", {"controller": {"gains_file": "other_format.toml"}}, "other_format.toml: format: expected", FileFormatError),
    ("gains-file-unknown-gain", {"controller": {"gains_file": "unknown_gain.toml"}}, "unknown_gain.toml: gains: unknown gain 'kq'", FileFormatError),
    ("gains-file-other-controller", {"controller": {"gains_file": "pd_gains.toml"}}, "holds pd gains, but controller.kind is 'se3'", InvalidInput),
    ("gains-file-other-vehicle", {"controller": {"gains_file": "hummingbird_gains.toml"}},
     "hummingbird_gains.toml: tuned for hummingbird (mass", InvalidInput),
    ("gains-file-overridden-vehicle", {"controller": {"gains_file": "crazyflie_gains.toml"}, "vehicle.overrides": {"mass": 0.05}},
     "crazyflie_gains.toml: tuned for crazyflie (mass 0.03", InvalidInput),
    ("gains-file-no-identity", {"controller": {"gains_file": "v1_gains.toml"}}, "v1_gains.toml: does not record the vehicle", InvalidInput),
    ("gains-file-identity-missing-key", {"controller": {"gains_file": "no_mass_gains.toml"}}, "no_mass_gains.toml: [vehicle]: missing 'mass'", FileFormatError),
    ("gains-file-mismatch-flag", {"controller": {"allow_vehicle_mismatch": "yes"}}, "[controller] allow_vehicle_mismatch: expected true or false", InvalidInput),
    ("gains-file-number", {"controller": {"gains_file": 3}}, "[controller] gains_file: expected a string", InvalidInput),
    ("controller-unknown", {"controller": {"gain": 1.0}}, "[controller] unknown key 'gain'", InvalidInput),
    # [disturbances]
    ("wind-short", {"disturbances": {"wind": [1.0, 0.0]}}, "[disturbances] wind: expected a list of 3", InvalidInput),
    ("gust-negative", {"disturbances": {"gust_std": -0.1}}, "[disturbances] gust_std: expected a non-negative", InvalidInput),
    ("gust-time-zero", {"disturbances": {"gust_time_constant": 0.0}}, "[disturbances] gust_time_constant: expected a positive", InvalidInput),
    ("noise-string", {"disturbances": {"position_noise": "low"}}, "[disturbances] position_noise: expected a number", InvalidInput),
    ("drag-string", {"disturbances": {"drag": "some"}}, "[disturbances] drag: expected a list of 3", InvalidInput),
    ("disturbances-unknown", {"disturbances": {"rain": 1.0}}, "[disturbances] unknown key 'rain'", InvalidInput),
    # [simulation]
    ("dt-zero", {"simulation": {"dt": 0.0}}, "[simulation] dt: expected a positive", InvalidInput),
    ("dt-tiny-memory", {"simulation": {"dt": 1e-7}}, "[simulation] dt: the flight history needs about", InvalidInput),
    ("settle-negative", {"simulation": {"settle_time": -1.0}}, "[simulation] settle_time: expected a non-negative", InvalidInput),
    ("simulation-unknown", {"simulation": {"steps": 10}}, "[simulation] unknown key 'steps'", InvalidInput),
]

# (id, changes on GROUND, fragment, error): ground-robot scenarios
GROUND_SCENARIOS = [
    ("ground-map-missing", {"world": {"builtin": DROP, "map": "nope.map"}}, "nope.map: no such MovingAI map file", FileFormatError),
    ("ground-map-folder", {"world": {"builtin": DROP, "map": "folder.json"}}, "folder.json: is a folder", FileFormatError),
    ("ground-map-latin1", {"world": {"builtin": DROP, "map": "latin1.map"}}, "latin1.map: expected ASCII text", FileFormatError),
    ("ground-map-header", {"world": {"builtin": DROP, "map": "bad_header.map"}}, "bad_header.map:1: expected 'type octile'", FileFormatError),
    ("ground-start-outside", {"mission": {"start": [-3.0, 5.0, 0.0]}}, "mission.start: [-3.0, 5.0, 0.0] is outside the map", InvalidInput),
    ("ground-goal-in-shelf", {"mission": {"goal": [2.8, 2.0, 0.0]}}, "mission.goal: [2.8, 2.0, 0.0] is inside an obstacle", InvalidInput),
    ("ground-world-3d", {"world": {"builtin": "window"}}, "world.builtin: a ground robot needs a 2-D map", InvalidInput),
]

# (id, changes on PAYLOAD, fragment, error): a load on a cable
PAYLOAD_SCENARIOS = [
    ("payload-length-zero", {"payload": {"cable_length": 0}}, "[payload] cable_length: expected a positive number", InvalidInput),
    ("payload-length-negative", {"payload": {"cable_length": -0.5}}, "[payload] cable_length: expected a positive", InvalidInput),
    ("payload-mass-zero", {"payload": {"mass": 0}}, "[payload] mass: expected a positive number", InvalidInput),
    ("payload-mass-negative", {"payload": {"mass": -0.1}}, "[payload] mass: expected a positive number", InvalidInput),
    ("payload-overload", {"payload": {"mass": 10.0}}, "[payload] mass: the quadrotor and a 10 kg load weigh", InvalidInput),
    ("payload-unknown-key", {"payload": {"length": 1.0}}, "[payload] unknown key 'length'", InvalidInput),
    ("payload-on-a-ground-robot", {"": {"robot": "unicycle"}}, "[payload] a load hangs from a quadrotor", InvalidInput),
    ("payload-polytope-world", {"world": {"bounds": DROP, "boxes": DROP, "builtin": "rubble"}},
     "[world]: the payload mission measures clearances exactly against boxes", InvalidInput),
    ("payload-land", {"mission": {"land": True}}, "[mission] land: a payload mission holds the load", InvalidInput),
    ("payload-filter", {"estimation": {"filter": "ekf"}}, "[estimation] filter: the payload loop", InvalidInput),
    ("payload-gusts", {"disturbances": {"gust_std": 0.2}}, "[disturbances] gust_std: the payload loop", InvalidInput),
    ("payload-sampling-planner", {"planner": {"algorithm": "rrtstar"}}, "[planner] algorithm: the payload mission",
     InvalidInput),
    ("payload-order-low", {"trajectory": {"order": 3}}, "[trajectory] order: the load trajectory must be C^6", InvalidInput),
    ("payload-start-in-wall", {"mission": {"start": [2.75, 2.0, 0.5]}}, "mission.start: the load hanging still",
     InvalidInput),
    ("payload-goal-under-ceiling", {"mission": {"goal": [5.0, 2.0, 2.6]}}, "mission.goal: the load hanging still",
     InvalidInput),
    ("payload-window-unknown-key", _window(height=1.0), "[payload.window] unknown key 'height'", InvalidInput),
    ("payload-window-vias-zero", _window(vias=0), "[payload.window] vias: expected an integer >= 1", InvalidInput),
    ("payload-window-duration-zero", _window(duration=0), "[payload.window] duration: expected a positive", InvalidInput),
    ("payload-window-inverted", _window(opening_upper=[2.6, 0.5]), "[payload.window] opening_upper: the opening's z",
     InvalidInput),
    ("payload-window-outside", _window(opening_upper=[4.5, 1.8]), "[payload.window] opening_lower: the opening",
     InvalidInput),
    ("payload-window-smaller-than-the-quadrotor", _window(opening_lower=[1.8, 1.0], opening_upper=[2.15, 1.35]),
     "[payload.window] opening_upper: the opening's smaller side, 0.35 m, does not pass the quadrotor", InvalidInput),
    ("payload-window-smaller-than-the-load", {**_window(opening_lower=[1.7, 1.0], opening_upper=[2.3, 1.6]),
                                              "payload": {"load_radius": 0.35}},
     "does not pass the load (0.7 m across)", InvalidInput),
    ("payload-window-no-room", {**WINDOW, "world": {"bounds": DROP, "boxes": DROP, "builtin": "window"}},
     "[world] bounds: a window mission's world is a room", InvalidInput),
    ("payload-window-wall-outside", _window(wall_x=7.0), "[payload.window] wall_x: 7 m is not inside the room",
     InvalidInput),
]

# (id, bytes of the scenario file, fragment, error): files that are not scenarios at all
RAW_SCENARIOS = [
    ("scenario-bad-toml", b"[mission\nstart = [0, 0, 1]\n", "raw-bad-toml.toml: invalid TOML", FileFormatError),
    ("scenario-latin1", "name = \"caf\u00e9\"\n".encode("latin-1"), "raw-latin1.toml:1: not UTF-8", FileFormatError),
    ("scenario-binary", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "raw-binary.toml:1: not UTF-8", FileFormatError),
    ("scenario-utf16", "[mission]\n".encode("utf-16"), "raw-utf16.toml:1: not UTF-8", FileFormatError),
    ("scenario-empty", b"", "[mission] start: missing", InvalidInput),
    ("scenario-table-scalar", b"mission = 3\n", "mission: expected a table", InvalidInput),
    ("scenario-duplicate-key", b"[mission]\nstart = [1, 1, 1]\nstart = [2, 2, 2]\n", "invalid TOML", FileFormatError),
]
