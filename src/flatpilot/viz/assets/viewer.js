/* flatpilot viewer: a small self-contained 3-D renderer for a flight scene on an HTML canvas.
 *
 * Reads the scene JSON embedded in the page's element with id "flatpilot-scene".
 * World frame z up, metres; quaternions scalar-last [x, y, z, w], body to world.
 * Painter's algorithm: back faces culled, visible faces and polyline chunks sorted far to near.
 * Test and scripting hooks: window.flatpilotViewer.
 */
(function () {
  "use strict";

  var OBSTACLE_RGB = [124, 138, 156];
  var LIGHT = normalize([0.3, -0.5, 0.8]);
  var ROBOT_COLORS = [
    { planned: "#1c7ed6", flown: "#e8590c" },
    { planned: "#7048e8", flown: "#2b8a3e" },
    { planned: "#0c8599", flown: "#c2255c" },
    { planned: "#5f3dc4", flown: "#e67700" }
  ];
  var PATH_COLOR = "#6c757d";
  var LOAD_COLOR = "#f59f00";
  var CABLE_COLOR = "#343a40";
  var ESTIMATE_COLOR = "#364fc7";
  var ELLIPSE_COLOR = "#d6336c";
  var MARKER_COLORS = ["#2f9e44", "#f08c00", "#1098ad", "#ae3ec9", "#d6336c"];
  var FOV_Y = 40 * Math.PI / 180;
  var CHUNK = 24;
  var EDGE_COLOR = "rgba(33,37,41,0.28)";
  var MAX_TILES = 512;

  var scene = JSON.parse(document.getElementById("flatpilot-scene").textContent);
  var canvas = document.getElementById("fp-canvas");
  var ctx = canvas.getContext("2d");
  var ui = {
    play: document.getElementById("fp-play"),
    slider: document.getElementById("fp-slider"),
    time: document.getElementById("fp-time"),
    speed: document.getElementById("fp-speed"),
    reset: document.getElementById("fp-reset"),
    seeThrough: document.getElementById("fp-see-through"),
    legend: document.getElementById("fp-legend"),
    hud: document.getElementById("fp-hud")
  };

  var b = scene.bounds;
  var center = [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2];
  var extent = [b[1] - b[0], b[3] - b[2], b[5] - b[4]];
  var diag = Math.hypot(extent[0], extent[1], extent[2]);
  var TILE = diag / 10 * Math.max(1, Math.sqrt((6 * scene.boxes.length + scene.polytopes.length * 8) / 1500));

  var view = { width: 1, height: 1, focal: 1, eye: [0, 0, 0], r: [1, 0, 0], u: [0, 0, 1], f: [0, 1, 0] };
  var camera = { target: center.slice(), azimuth: -70 * Math.PI / 180, elevation: 30 * Math.PI / 180, distance: diag };
  var state = { t: 0, playing: false, speed: 1, lastFrame: null, renders: 0, frameMs: 0, pending: false, seeThrough: false };

  var faces = buildFaces(scene);
  var robots = scene.robots.map(buildRobot);
  var timeRange = findTimeRange(robots);
  state.t = timeRange[0];

  /* ---------- vector helpers ---------- */

  function sub(a, c) { return [a[0] - c[0], a[1] - c[1], a[2] - c[2]]; }
  function dot(a, c) { return a[0] * c[0] + a[1] * c[1] + a[2] * c[2]; }
  function cross(a, c) { return [a[1] * c[2] - a[2] * c[1], a[2] * c[0] - a[0] * c[2], a[0] * c[1] - a[1] * c[0]]; }
  function normalize(a) { var n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }
  function dist(a, c) { return Math.hypot(a[0] - c[0], a[1] - c[1], a[2] - c[2]); }
  function midpoint(a, c) { return [(a[0] + c[0]) / 2, (a[1] + c[1]) / 2, (a[2] + c[2]) / 2]; }

  function niceStep(raw) {
    var p = Math.pow(10, Math.floor(Math.log10(raw)));
    var m = raw / p;
    return (m <= 1 ? 1 : m <= 2 ? 2 : m <= 5 ? 5 : 10) * p;
  }

  function fmt(x, digits) {
    var s = x.toFixed(digits);
    return s === "-" + (0).toFixed(digits) ? (0).toFixed(digits) : s;
  }

  /* ---------- scene preparation ---------- */

  function shadeColor(normal, rgb) {
    var k = 0.5 + 0.5 * Math.max(0, dot(normal, LIGHT));
    return "rgb(" + Math.round(rgb[0] * k) + "," + Math.round(rgb[1] * k) + "," + Math.round(rgb[2] * k) + ")";
  }

  function boxFaces(box) {
    var x = [box[0], box[1]], y = [box[2], box[3]], z = [box[4], box[5]];
    var corner = function (i, j, k) { return [x[i], y[j], z[k]]; };
    return [
      [[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1], [-1, 0, 0]],
      [[1, 0, 0], [1, 0, 1], [1, 1, 1], [1, 1, 0], [1, 0, 0]],
      [[0, 0, 0], [0, 0, 1], [1, 0, 1], [1, 0, 0], [0, -1, 0]],
      [[0, 1, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1], [0, 1, 0]],
      [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, -1]],
      [[0, 0, 1], [0, 1, 1], [1, 1, 1], [1, 0, 1], [0, 0, 1]]
    ].map(function (spec) {
      return makeFace(spec.slice(0, 4).map(function (c) { return corner(c[0], c[1], c[2]); }), spec[4]);
    });
  }

  /* A face is cut into triangles no longer than TILE, each depth-sorted on its own, so a long wall
   * hides what is behind its near end; edges[i] says whether triangle edge i lies on the face's outline. */
  function makeFace(points, normal) {
    var tiles = [], small = diameter(points) <= TILE;
    if (small) { tiles.push(makeTile(points, points.map(function () { return true; }))); }
    for (var i = 1; !small && i + 1 < points.length; i++) {
      splitTriangle([points[0], points[i], points[i + 1]], [i === 1, true, i + 2 === points.length], tiles);
    }
    return { normal: normal, points: points, centre: centroid(points), color: shadeColor(normal, OBSTACLE_RGB), tiles: tiles,
      sx: [], sy: [] };
  }

  function makeTile(points, edges) {
    return { p: points, edges: edges, centroid: centroid(points), sx: [], sy: [] };
  }

  function diameter(points) {
    var d = 0;
    points.forEach(function (a) { points.forEach(function (c) { d = Math.max(d, dist(a, c)); }); });
    return d;
  }

  function splitTriangle(t, edges, out) {
    var len = [dist(t[0], t[1]), dist(t[1], t[2]), dist(t[2], t[0])];
    var k = len[0] >= len[1] && len[0] >= len[2] ? 0 : len[1] >= len[2] ? 1 : 2;
    if (len[k] <= TILE || out.length >= MAX_TILES) {
      out.push(makeTile(t, edges));
      return;
    }
    var a = t[k], c = t[(k + 1) % 3], o = t[(k + 2) % 3], m = midpoint(a, c);
    splitTriangle([a, m, o], [edges[k], false, edges[(k + 2) % 3]], out);
    splitTriangle([m, c, o], [edges[k], edges[(k + 1) % 3], false], out);
  }

  function newellNormal(points) {
    var n = [0, 0, 0];
    for (var i = 0; i < points.length; i++) {
      var a = points[i], c = points[(i + 1) % points.length];
      n[0] += (a[1] - c[1]) * (a[2] + c[2]);
      n[1] += (a[2] - c[2]) * (a[0] + c[0]);
      n[2] += (a[0] - c[0]) * (a[1] + c[1]);
    }
    return normalize(n);
  }

  function centroid(points) {
    var c = [0, 0, 0];
    points.forEach(function (p) { c[0] += p[0] / points.length; c[1] += p[1] / points.length; c[2] += p[2] / points.length; });
    return c;
  }

  function polytopeFaces(poly) {
    var v = poly.vertices, mid = centroid(v);
    return poly.faces.map(function (idx) {
      var pts = idx.map(function (i) { return v[i]; }), n = newellNormal(pts);
      return dot(n, sub(centroid(pts), mid)) < 0 ? makeFace(pts.slice().reverse(), [-n[0], -n[1], -n[2]]) : makeFace(pts, n);
    });
  }

  function buildFaces(sc) {
    var out = [];
    sc.boxes.forEach(function (box) { out.push.apply(out, boxFaces(box)); });
    sc.polytopes.forEach(function (poly) { out.push.apply(out, polytopeFaces(poly)); });
    return out;
  }

  function makeLine(points, times) {
    var n = points.length, xyz = new Float64Array(3 * n);
    for (var i = 0; i < n; i++) { xyz[3 * i] = points[i][0]; xyz[3 * i + 1] = points[i][1]; xyz[3 * i + 2] = points[i][2]; }
    return { n: n, xyz: xyz, t: times ? Float64Array.from(times) : null, chunks: lineChunks(points),
      sx: new Float64Array(n), sy: new Float64Array(n), sz: new Float64Array(n) };
  }

  /* Index ranges [i0, i1] of at most CHUNK samples and about TILE metres, depth-sorted one by one. */
  function lineChunks(points) {
    var chunks = [], i0 = 0, length = 0;
    for (var i = 1; i < points.length; i++) {
      length += dist(points[i - 1], points[i]);
      if (i - i0 >= CHUNK || length >= TILE || i === points.length - 1) { chunks.push([i0, i]); i0 = i; length = 0; }
    }
    return points.length === 1 ? [[0, 0]] : chunks;
  }

  /* The polyline with points inserted so that no segment is longer than TILE / 2. */
  function densify(points) {
    var out = [points[0]];
    for (var i = 1; i < points.length; i++) {
      var a = points[i - 1], c = points[i], n = Math.ceil(dist(a, c) / (TILE / 2));
      for (var k = 1; k <= n; k++) {
        var w = k / n;
        out.push([a[0] + w * (c[0] - a[0]), a[1] + w * (c[1] - a[1]), a[2] + w * (c[2] - a[2])]);
      }
    }
    return out;
  }

  function visualScale(arm) {
    var want = 0.03 * diag / arm;
    if (want <= 1) { return 1; }
    var p = Math.pow(10, Math.floor(Math.log10(want))), m = want / p;
    return (m >= 5 ? 5 : m >= 2 ? 2 : 1) * p;
  }

  function robotColors(i) {
    // the first four from the table, then hues by the golden angle: every robot its own colour
    if (i < ROBOT_COLORS.length) { return ROBOT_COLORS[i]; }
    var hue = (i * 137.508) % 360;
    return { planned: hslHex(hue, 0.7, 0.42), flown: hslHex((hue + 180) % 360, 0.75, 0.45) };
  }

  function hslHex(h, s, l) {
    var a = s * Math.min(l, 1 - l);
    function channel(n) {
      var k = (n + h / 30) % 12, v = l - a * Math.max(-1, Math.min(k - 3, 9 - k, 1));
      return ("0" + Math.round(255 * v).toString(16)).slice(-2);
    }
    return "#" + channel(0) + channel(8) + channel(4);
  }

  function buildRobot(r, i) {
    var motion = r.flown || r.planned;
    return {
      name: r.name, frame: r.frame, arm: r.arm_length, scale: visualScale(r.arm_length),
      colors: robotColors(i),
      path: r.path ? makeLine(densify(r.path), null) : null,
      waypoints: r.path ? makeLine(r.path, null) : null,
      planned: r.planned ? makeLine(r.planned.p, r.planned.t) : null,
      flown: r.flown ? makeLine(r.flown.p, r.flown.t) : null,
      quat: r.flown ? r.flown.q : null,
      load: r.load ? makeLine(r.load.p, r.load.t) : null,
      loadRadius: r.load_radius || 0.05,
      estimate: r.estimate ? makeLine(r.estimate.p, r.estimate.t) : null,
      ellipses: (r.ellipses || []).map(function (e) { return makeLine(e, null); }),
      motion: motion ? (r.flown ? "flown" : "planned") : null,
      rest: r.path ? r.path[0] : null
    };
  }

  function findTimeRange(list) {
    var lo = Infinity, hi = -Infinity;
    list.forEach(function (r) {
      [r.planned, r.flown, r.load].forEach(function (s) {
        if (s) { lo = Math.min(lo, s.t[0]); hi = Math.max(hi, s.t[s.n - 1]); }
      });
    });
    return isFinite(lo) ? [lo, hi] : [0, 0];
  }

  /* ---------- camera and projection ---------- */

  function updateView() {
    var ce = Math.cos(camera.elevation), se = Math.sin(camera.elevation);
    var dir = [ce * Math.cos(camera.azimuth), ce * Math.sin(camera.azimuth), se];
    view.eye = [camera.target[0] + camera.distance * dir[0], camera.target[1] + camera.distance * dir[1],
      camera.target[2] + camera.distance * dir[2]];
    view.f = [-dir[0], -dir[1], -dir[2]];
    view.r = normalize(cross(view.f, [0, 0, 1]));
    view.u = cross(view.r, view.f);
    view.focal = 0.5 * view.height / Math.tan(FOV_Y / 2);
    view.near = 1e-3 * camera.distance;
  }

  function toCamera(p) {
    var d = sub(p, view.eye);
    return [dot(d, view.r), dot(d, view.u), dot(d, view.f)];
  }

  function screenOf(c) {
    return [view.width / 2 + view.focal * c[0] / c[2], view.height / 2 - view.focal * c[1] / c[2]];
  }

  function project(p) {
    var c = toCamera(p);
    return c[2] > view.near ? screenOf(c).concat([c[2]]) : null;
  }

  function projectLine(line) {
    var e = view.eye, r = view.r, u = view.u, f = view.f, w2 = view.width / 2, h2 = view.height / 2;
    for (var i = 0; i < line.n; i++) {
      var dx = line.xyz[3 * i] - e[0], dy = line.xyz[3 * i + 1] - e[1], dz = line.xyz[3 * i + 2] - e[2];
      var z = dx * f[0] + dy * f[1] + dz * f[2];
      line.sz[i] = z;
      line.sx[i] = w2 + view.focal * (dx * r[0] + dy * r[1] + dz * r[2]) / z;
      line.sy[i] = h2 - view.focal * (dx * u[0] + dy * u[1] + dz * u[2]) / z;
    }
  }

  function fitCamera() {
    camera.target = center.slice();
    camera.azimuth = -70 * Math.PI / 180;
    camera.elevation = 30 * Math.PI / 180;
    camera.distance = diag;
    for (var it = 0; it < 8; it++) {
      updateView();
      var worst = 0;
      for (var c = 0; c < 8; c++) {
        var s = project([b[c & 1 ? 1 : 0], b[c & 2 ? 3 : 2], b[c & 4 ? 5 : 4]]);
        if (!s) { worst = 2; break; }
        worst = Math.max(worst, Math.abs(s[0] - view.width / 2) / (0.42 * view.width),
          Math.abs(s[1] - view.height / 2) / (0.40 * view.height));
      }
      camera.distance *= Math.max(0.5, Math.min(2, worst));
    }
    updateView();
  }

  /* ---------- time and vehicle pose ---------- */

  function locate(times, n, t) {
    if (t <= times[0]) { return { k: 0, w: 0 }; }
    if (t >= times[n - 1]) { return { k: n - 1, w: 0 }; }
    var lo = 0, hi = n - 1;
    while (hi - lo > 1) {
      var mid = (lo + hi) >> 1;
      if (times[mid] <= t) { lo = mid; } else { hi = mid; }
    }
    var span = times[hi] - times[lo];
    return { k: lo, w: span > 0 ? (t - times[lo]) / span : 0 };
  }

  function quatAt(q, k, w) {
    var a = q[k], c = q[Math.min(k + 1, q.length - 1)];
    var s = dot4(a, c) < 0 ? -1 : 1, out = [0, 0, 0, 0];
    for (var i = 0; i < 4; i++) { out[i] = (1 - w) * a[i] + w * s * c[i]; }
    var n = Math.hypot(out[0], out[1], out[2], out[3]) || 1;
    return out.map(function (x) { return x / n; });
  }

  function dot4(a, c) { return a[0] * c[0] + a[1] * c[1] + a[2] * c[2] + a[3] * c[3]; }

  function rotmat(q) {
    var x = q[0], y = q[1], z = q[2], w = q[3];
    return [
      [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]
    ];
  }

  function pose(robot, t) {
    var line = robot.motion ? robot[robot.motion] : null;
    if (!line) {
      return robot.rest ? { p: robot.rest.slice(), R: rotmat([0, 0, 0, 1]), k: 0, speed: 0 } : null;
    }
    var at = locate(line.t, line.n, t), k = at.k, k1 = Math.min(k + 1, line.n - 1), p = [0, 0, 0];
    for (var i = 0; i < 3; i++) { p[i] = (1 - at.w) * line.xyz[3 * k + i] + at.w * line.xyz[3 * k1 + i]; }
    var dt = line.t[k1] - line.t[k];
    var speed = dt > 0 ? Math.hypot(line.xyz[3 * k1] - line.xyz[3 * k], line.xyz[3 * k1 + 1] - line.xyz[3 * k + 1],
      line.xyz[3 * k1 + 2] - line.xyz[3 * k + 2]) / dt : 0;
    var q = robot.quat ? quatAt(robot.quat, k, at.w) : [0, 0, 0, 1];
    return { p: p, R: rotmat(q), k: k, speed: speed };
  }

  /* The load's position at time t (linear between its samples), or null without a load. */
  function loadAt(robot, t) {
    var line = robot.load;
    if (!line) { return null; }
    var at = locate(line.t, line.n, t), k = at.k, k1 = Math.min(k + 1, line.n - 1), p = [0, 0, 0];
    for (var i = 0; i < 3; i++) { p[i] = (1 - at.w) * line.xyz[3 * k + i] + at.w * line.xyz[3 * k1 + i]; }
    return p;
  }

  function rotorDirections(frame) {
    var h = Math.SQRT1_2;
    return frame === "+" ? [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
      : [[h, h, 0], [h, -h, 0], [-h, -h, 0], [-h, h, 0]];
  }

  function bodyToWorld(R, v) {
    return [R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2], R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
      R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2]];
  }

  /* ---------- drawing ---------- */

  function drawPolygon2D(xs, ys, fill, stroke, width) {
    ctx.beginPath();
    ctx.moveTo(xs[0], ys[0]);
    for (var i = 1; i < xs.length; i++) { ctx.lineTo(xs[i], ys[i]); }
    ctx.closePath();
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = width || 1; ctx.stroke(); }
  }

  function segment3D(a, c) {
    var ca = toCamera(a), cc = toCamera(c), near = view.near;
    if (ca[2] <= near && cc[2] <= near) { return null; }
    if (ca[2] <= near || cc[2] <= near) {
      var s = (near - ca[2]) / (cc[2] - ca[2]), m = [0, 0, near];
      m[0] = ca[0] + s * (cc[0] - ca[0]); m[1] = ca[1] + s * (cc[1] - ca[1]);
      if (ca[2] <= near) { ca = m; } else { cc = m; }
    }
    return [screenOf(ca), screenOf(cc)];
  }

  function strokeSegments(segments, color, width, dash) {
    ctx.beginPath();
    segments.forEach(function (pair) {
      var s = segment3D(pair[0], pair[1]);
      if (s) { ctx.moveTo(s[0][0], s[0][1]); ctx.lineTo(s[1][0], s[1][1]); }
    });
    ctx.setLineDash(dash || []);
    ctx.strokeStyle = color;
    ctx.lineWidth = width;
    ctx.stroke();
    ctx.setLineDash([]);
  }

  function drawBackground() {
    var g = ctx.createLinearGradient(0, 0, 0, view.height);
    g.addColorStop(0, "#fbfcfd");
    g.addColorStop(1, "#e4e9ee");
    ctx.fillStyle = g;
    ctx.fillRect(0, 0, view.width, view.height);
  }

  function floorCorners() {
    return [[b[0], b[2], b[4]], [b[1], b[2], b[4]], [b[1], b[3], b[4]], [b[0], b[3], b[4]]];
  }

  function drawFloor() {
    var pts = floorCorners().map(project);
    if (pts.every(Boolean)) {
      drawPolygon2D(pts.map(function (p) { return p[0]; }), pts.map(function (p) { return p[1]; }),
        view.eye[2] >= b[4] ? "rgba(233,237,241,0.9)" : "rgba(233,237,241,0.35)", null);
    }
    var step = niceStep(Math.max(extent[0], extent[1]) / 14), lines = [];
    for (var x = Math.ceil(b[0] / step) * step; x <= b[1] + 1e-9; x += step) { lines.push([[x, b[2], b[4]], [x, b[3], b[4]]]); }
    for (var y = Math.ceil(b[2] / step) * step; y <= b[3] + 1e-9; y += step) { lines.push([[b[0], y, b[4]], [b[1], y, b[4]]]); }
    strokeSegments(lines, "rgba(134,142,150,0.35)", 1);
    var c = floorCorners();
    strokeSegments([[c[0], c[1]], [c[1], c[2]], [c[2], c[3]], [c[3], c[0]]], "rgba(73,80,87,0.55)", 1.2);
    var up = [];
    c.forEach(function (p) { up.push([p, [p[0], p[1], b[5]]]); });
    c.forEach(function (p, i) { var q = c[(i + 1) % 4]; up.push([[p[0], p[1], b[5]], [q[0], q[1], b[5]]]); });
    strokeSegments(up, "rgba(134,142,150,0.28)", 1, [4, 4]);
  }

  function label(text, p, align, color, font) {
    var s = project(p);
    if (s) { screenLabel(text, s[0], s[1], align, color, font); }
  }

  function screenLabel(text, x, y, align, color, font) {
    ctx.font = font || "12px system-ui, -apple-system, 'Segoe UI', Roboto, Arial, sans-serif";
    ctx.textAlign = align || "center";
    ctx.textBaseline = "middle";
    ctx.lineJoin = "round";
    ctx.lineWidth = 3;
    ctx.strokeStyle = "rgba(255,255,255,0.85)";
    ctx.strokeText(text, x, y);
    ctx.fillStyle = color || "#495057";
    ctx.fillText(text, x, y);
  }

  function nearerEdge(axis) {
    var lo = b[2 * axis], hi = b[2 * axis + 1];
    return Math.abs(view.eye[axis] - lo) < Math.abs(view.eye[axis] - hi) ? [lo, -1] : [hi, 1];
  }

  function drawAxisTicks() {
    var ex = nearerEdge(1), ey = nearerEdge(0), off = 0.05 * Math.max(extent[0], extent[1]);
    var yLab = ex[0] + ex[1] * off, xLab = ey[0] + ey[1] * off;
    var sx = niceStep(extent[0] / 6), sy = niceStep(extent[1] / 6);
    var digits = function (s) { return s >= 1 ? 0 : Math.ceil(-Math.log10(s)); };
    for (var x = Math.ceil(b[0] / sx) * sx; x <= b[1] + 1e-9; x += sx) { label(fmt(x, digits(sx)), [x, yLab, b[4]]); }
    for (var y = Math.ceil(b[2] / sy) * sy; y <= b[3] + 1e-9; y += sy) { label(fmt(y, digits(sy)), [xLab, y, b[4]]); }
    var bold = "600 13px system-ui, -apple-system, 'Segoe UI', Roboto, Arial, sans-serif";
    label("x (m)", [center[0], ex[0] + ex[1] * 2.6 * off, b[4]], "center", "#343a40", bold);
    label("y (m)", [ey[0] + ey[1] * 2.6 * off, center[1], b[4]], "center", "#343a40", bold);
    var corner = leftmostCorner(), foot = project(corner), head = project([corner[0], corner[1], b[5]]);
    var height = foot && head ? Math.hypot(head[0] - foot[0], head[1] - foot[1]) : 0;
    if (height < 40) { return; }
    var sz = niceStep(extent[2] / Math.max(1, Math.min(4, height / 30)));
    for (var z = Math.ceil(b[4] / sz) * sz; z <= b[5] + 1e-9; z += sz) {
      var s = project([corner[0], corner[1], z]);
      if (s && z > b[4] + 1e-9) { screenLabel(fmt(z, digits(sz)), s[0] - 8, s[1], "right"); }
    }
    label("z (m)", [corner[0], corner[1], b[5] + 0.08 * extent[2]], "center", "#343a40", bold);
  }

  function leftmostCorner() {
    var best = null, bestX = Infinity;
    floorCorners().forEach(function (c) {
      var s = project(c);
      if (s && s[0] < bestX) { bestX = s[0]; best = c; }
    });
    return best || floorCorners()[0];
  }

  /* Solid faces go tile by tile (occlusion); see-through faces whole, as their order matters little. */
  function faceItems(items) {
    var e = view.eye;
    faces.forEach(function (face) {
      if (dot(sub(face.points[0], e), face.normal) >= 0) { return; }
      if (state.seeThrough) {
        if (projectInto(face, face.points)) { items.push({ depth: dot(sub(face.centre, e), view.f), draw: drawFace, face: face }); }
        return;
      }
      face.tiles.forEach(function (tile) {
        if (projectInto(tile, tile.p)) { items.push({ depth: dot(sub(tile.centroid, e), view.f), draw: drawTile, face: face, tile: tile }); }
      });
    });
  }

  function projectInto(target, points) {
    for (var i = 0; i < points.length; i++) {
      var s = project(points[i]);
      if (!s) { return false; }
      target.sx[i] = s[0]; target.sy[i] = s[1];
    }
    return true;
  }

  function drawFace(item) {
    ctx.globalAlpha = 0.3;
    drawPolygon2D(item.face.sx, item.face.sy, item.face.color, EDGE_COLOR, 1);
    ctx.globalAlpha = 1;
  }

  function drawTile(item) {
    var t = item.tile;
    drawPolygon2D(t.sx, t.sy, item.face.color, null);
    if (t.p.length === 3) { strokeTileEdges(t, false, item.face.color); }  // hides the seams between tiles
    strokeTileEdges(t, true, EDGE_COLOR);
  }

  function strokeTileEdges(t, outline, color) {
    var n = t.p.length;
    ctx.beginPath();
    for (var i = 0; i < n; i++) {
      if (t.edges[i] === outline) { ctx.moveTo(t.sx[i], t.sy[i]); ctx.lineTo(t.sx[(i + 1) % n], t.sy[(i + 1) % n]); }
    }
    ctx.strokeStyle = color;
    ctx.lineWidth = 1;
    ctx.stroke();
  }

  function lineItems(items, line, style, split) {
    if (!line) { return; }
    projectLine(line);
    line.chunks.forEach(function (chunk) {
      var mid = (chunk[0] + chunk[1]) >> 1;
      items.push({ depth: line.sz[mid] + style.bias, draw: drawChunk, line: line, i0: chunk[0], i1: chunk[1], style: style, split: split });
    });
  }

  function strokeRange(line, i0, i1, tail) {
    var near = view.near, open = false;
    ctx.beginPath();
    for (var i = i0; i <= i1; i++) {
      if (line.sz[i] <= near) { open = false; continue; }
      if (open) { ctx.lineTo(line.sx[i], line.sy[i]); } else { ctx.moveTo(line.sx[i], line.sy[i]); open = true; }
    }
    if (tail && open) { ctx.lineTo(tail[0], tail[1]); }
    ctx.stroke();
  }

  function applyStroke(style, faded) {
    ctx.strokeStyle = style.color;
    ctx.lineWidth = style.width;
    ctx.globalAlpha = faded ? 0.28 : style.alpha;
    ctx.setLineDash(style.dash || []);
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
  }

  function drawChunk(item) {
    var line = item.line, split = item.split;
    if (!split) {
      applyStroke(item.style, false);
      strokeRange(line, item.i0, item.i1, null);
    } else {
      if (split.k >= item.i0) {
        applyStroke(item.style, false);
        strokeRange(line, item.i0, Math.min(split.k, item.i1), split.k < item.i1 ? split.tip : null);
      }
      if (split.k < item.i1) {
        applyStroke(item.style, true);
        strokeRange(line, Math.max(split.k, item.i0), item.i1, null);
      }
    }
    ctx.globalAlpha = 1;
    ctx.setLineDash([]);
  }

  function waypointItems(items, line) {
    if (!line) { return; }
    projectLine(line);
    for (var i = 0; i < line.n; i++) {
      if (line.sz[i] > view.near) { items.push({ depth: line.sz[i] - 1e-4 * diag, draw: drawWaypoint, x: line.sx[i], y: line.sy[i] }); }
    }
  }

  function drawWaypoint(item) {
    ctx.fillStyle = PATH_COLOR;
    ctx.beginPath();
    ctx.arc(item.x, item.y, 2.5, 0, 2 * Math.PI);
    ctx.fill();
  }

  function circle3D(c, e1, e2, radius, n) {
    var xs = [], ys = [];
    for (var i = 0; i < n; i++) {
      var a = 2 * Math.PI * i / n, ca = Math.cos(a) * radius, sa = Math.sin(a) * radius;
      var s = project([c[0] + ca * e1[0] + sa * e2[0], c[1] + ca * e1[1] + sa * e2[1], c[2] + ca * e1[2] + sa * e2[2]]);
      if (!s) { return null; }
      xs.push(s[0]); ys.push(s[1]);
    }
    return [xs, ys];
  }

  function markerItems(items) {
    scene.markers.forEach(function (m, i) {
      var s = project(m.position);
      var color = (typeof m.robot === "number") ? robotColors(m.robot).planned : MARKER_COLORS[i % MARKER_COLORS.length];
      if (s) { items.push({ depth: s[2], draw: drawMarker, marker: m, color: color }); }
    });
  }

  function drawMarker(item) {
    var m = item.marker, p = m.position;
    var disc = circle3D([p[0], p[1], p[2] + 1e-3 * diag], [1, 0, 0], [0, 1, 0], m.radius, 40);
    if (disc) { drawPolygon2D(disc[0], disc[1], hexAlpha(item.color, 0.3), item.color, 2); }
    var s = project(p);
    if (s) {
      ctx.fillStyle = item.color;
      ctx.beginPath();
      ctx.arc(s[0], s[1], 3, 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  function hexAlpha(hex, alpha) {
    var v = parseInt(hex.slice(1), 16);
    return "rgba(" + (v >> 16) + "," + ((v >> 8) & 255) + "," + (v & 255) + "," + alpha + ")";
  }

  function vehicleItems(items) {
    robots.forEach(function (robot) {
      var ps = pose(robot, state.t);
      if (!ps) { return; }
      robot.current = ps;
      var s = project(ps.p);
      if (s) { items.push({ depth: s[2] - 1e-3 * diag, draw: drawVehicle, robot: robot, pose: ps }); }
      var load = loadAt(robot, state.t), sl = load ? project(load) : null;
      if (sl) { items.push({ depth: Math.min(sl[2], s ? s[2] : sl[2]) - 2e-3 * diag, draw: drawLoad, robot: robot, pose: ps, load: load }); }
    });
  }

  /* The cable from the vehicle's centre to the load, and the load as a shaded ball of its true radius. */
  function drawLoad(item) {
    var p = item.pose.p, q = item.load, s = project(q);
    strokeSegments([[p, q]], CABLE_COLOR, 1.5);
    if (!s) { return; }
    var r = Math.max(2.5, view.focal * item.robot.loadRadius / s[2]);
    var g = ctx.createRadialGradient(s[0] - 0.35 * r, s[1] - 0.35 * r, 0.1 * r, s[0], s[1], r);
    g.addColorStop(0, "#ffe8a3");
    g.addColorStop(1, LOAD_COLOR);
    ctx.fillStyle = g;
    ctx.strokeStyle = "#a05a00";
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.arc(s[0], s[1], r, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  }

  function drawVehicle(item) {
    var robot = item.robot, p = item.pose.p, R = item.pose.R, L = robot.arm * robot.scale;
    strokeSegments([[p, [p[0], p[1], b[4]]]], "rgba(52,58,64,0.35)", 1, [3, 3]);
    var shadow = circle3D([p[0], p[1], b[4]], [1, 0, 0], [0, 1, 0], 1.2 * L, 24);
    if (shadow) { drawPolygon2D(shadow[0], shadow[1], "rgba(33,37,41,0.12)", null); }
    if (robot.frame === "ground") { drawGroundVehicle(robot, p, R, L); } else { drawQuadrotor(robot, p, R, L); }
    var s = project(p);
    if (s) {
      ctx.fillStyle = robot.colors.flown;
      ctx.beginPath();
      ctx.arc(s[0], s[1], 3.5, 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  function bodyPolygon(p, R, corners) {
    var xs = [], ys = [];
    for (var i = 0; i < corners.length; i++) {
      var w = bodyToWorld(R, corners[i]), s = project([p[0] + w[0], p[1] + w[1], p[2] + w[2]]);
      if (!s) { return null; }
      xs.push(s[0]); ys.push(s[1]);
    }
    return [xs, ys];
  }

  function drawGroundVehicle(robot, p, R, L) {
    var chassis = bodyPolygon(p, R, [[L, 0.7 * L, 0], [-L, 0.7 * L, 0], [-L, -0.7 * L, 0], [L, -0.7 * L, 0]]);
    if (chassis) { drawPolygon2D(chassis[0], chassis[1], hexAlpha(robot.colors.flown, 0.45), "#212529", 1.5); }
    var arrow = bodyPolygon(p, R, [[1.35 * L, 0, 0], [0.45 * L, 0.45 * L, 0], [0.45 * L, -0.45 * L, 0]]);
    if (arrow) { drawPolygon2D(arrow[0], arrow[1], "#e03131", "#c92a2a", 1); }
  }

  function drawQuadrotor(robot, p, R, L) {
    var e1 = bodyToWorld(R, [1, 0, 0]), e2 = bodyToWorld(R, [0, 1, 0]), e3 = bodyToWorld(R, [0, 0, 1]);
    var rotors = rotorDirections(robot.frame).map(function (d) {
      var w = bodyToWorld(R, d);
      var c = [p[0] + L * w[0], p[1] + L * w[1], p[2] + L * w[2]];
      return { c: c, front: d[0] > 0.1, depth: dot(sub(c, view.eye), view.f) };
    });
    strokeSegments(rotors.map(function (r) { return [p, r.c]; }), "#212529", 3);
    strokeSegments([[p, [p[0] + 0.6 * L * e3[0], p[1] + 0.6 * L * e3[1], p[2] + 0.6 * L * e3[2]]]], "#495057", 1.5);
    rotors.sort(function (a, c) { return c.depth - a.depth; });
    rotors.forEach(function (r) {
      var disc = circle3D(r.c, e1, e2, 0.45 * L, 20);
      if (disc) {
        drawPolygon2D(disc[0], disc[1], r.front ? "rgba(224,49,49,0.35)" : "rgba(73,80,87,0.3)",
          r.front ? "#e03131" : "#343a40", 1.5);
      }
    });
  }

  function flownSplit(robot) {
    var ps = robot.current;
    if (!robot.flown || !ps || robot.motion !== "flown") { return null; }
    return { k: ps.k, tip: project(ps.p) };
  }

  function robotLineItems(items) {
    robots.forEach(function (robot) {
      var c = robot.colors, bias = 1e-4 * diag;
      lineItems(items, robot.path, { color: PATH_COLOR, width: 1.5, alpha: 0.85, dash: [6, 5], bias: 2 * bias }, null);
      waypointItems(items, robot.waypoints);
      lineItems(items, robot.planned, { color: c.planned, width: 1.75, alpha: 0.95, dash: [7, 5], bias: -bias }, null);
      lineItems(items, robot.flown, { color: c.flown, width: 2.75, alpha: 1, bias: 0 }, flownSplit(robot));
      lineItems(items, robot.load, { color: LOAD_COLOR, width: 2, alpha: 0.9, bias: 0 }, null);
      estimateLineItems(items, robot, bias);
    });
  }

  /* A filter's estimated path (dotted) and its position-uncertainty outlines. */
  function estimateLineItems(items, robot, bias) {
    lineItems(items, robot.estimate, { color: ESTIMATE_COLOR, width: 1.5, alpha: 0.9, dash: [2, 4], bias: -2 * bias }, null);
    robot.ellipses.forEach(function (e) {
      lineItems(items, e, { color: ELLIPSE_COLOR, width: 1.25, alpha: 0.85, bias: -3 * bias }, null);
    });
  }

  function drawMarkerLabels() {
    scene.markers.forEach(function (m, i) {
      label(m.name, [m.position[0], m.position[1], m.position[2] + m.radius + 0.02 * diag], "center",
        MARKER_COLORS[i % MARKER_COLORS.length], "600 12px system-ui, -apple-system, 'Segoe UI', Roboto, Arial, sans-serif");
    });
  }

  function drawGizmo() {
    var o = [46, view.height - 46], len = 26;
    [["x", [1, 0, 0], "#e03131"], ["y", [0, 1, 0], "#2f9e44"], ["z", [0, 0, 1], "#1c7ed6"]].forEach(function (a) {
      var dx = dot(a[1], view.r) * len, dy = -dot(a[1], view.u) * len;
      ctx.strokeStyle = a[2];
      ctx.lineWidth = 2.5;
      ctx.beginPath();
      ctx.moveTo(o[0], o[1]);
      ctx.lineTo(o[0] + dx, o[1] + dy);
      ctx.stroke();
      ctx.fillStyle = a[2];
      ctx.font = "600 12px system-ui, -apple-system, 'Segoe UI', Roboto, Arial, sans-serif";
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      ctx.fillText(a[0], o[0] + 1.35 * dx, o[1] + 1.35 * dy);
    });
  }

  function render() {
    var t0 = performance.now();
    updateView();
    robots.forEach(function (robot) { robot.current = pose(robot, state.t); });
    drawBackground();
    drawFloor();
    var items = [];
    faceItems(items);
    markerItems(items);
    robotLineItems(items);
    vehicleItems(items);
    items.sort(function (a, c) { return c.depth - a.depth; });
    items.forEach(function (item) { item.draw(item); });
    drawAxisTicks();
    drawMarkerLabels();
    drawGizmo();
    updateReadouts();
    state.renders += 1;
    state.frameMs = performance.now() - t0;
  }

  function requestRender() {
    if (state.pending) { return; }
    state.pending = true;
    window.requestAnimationFrame(function (now) {
      state.pending = false;
      if (state.playing) { advance(now); }
      render();
    });
  }

  /* ---------- playback and controls ---------- */

  function advance(now) {
    if (state.lastFrame !== null) {
      setTimeValue(state.t + state.speed * (now - state.lastFrame) / 1000);
      if (state.t >= timeRange[1]) { pause(); return; }
    }
    state.lastFrame = now;
    requestRender();
  }

  function setTimeValue(t) {
    state.t = Math.min(timeRange[1], Math.max(timeRange[0], Number(t) || 0));
    ui.slider.value = String(state.t);
  }

  function play() {
    if (timeRange[1] <= timeRange[0]) { return; }
    if (state.t >= timeRange[1]) { setTimeValue(timeRange[0]); }
    state.playing = true;
    state.lastFrame = null;
    ui.play.textContent = "Pause";
    ui.play.classList.add("playing");
    requestRender();
  }

  function pause() {
    state.playing = false;
    ui.play.textContent = "Play";
    ui.play.classList.remove("playing");
    requestRender();
  }

  function setSeeThrough(on) {
    state.seeThrough = Boolean(on);
    ui.seeThrough.setAttribute("aria-pressed", String(state.seeThrough));
    requestRender();
  }

  function updateReadouts() {
    var digits = timeRange[1] - timeRange[0] >= 100 ? 1 : 2;
    ui.time.textContent = fmt(state.t, digits) + " / " + fmt(timeRange[1], digits) + " s";
    var lines = robots.filter(function (r) { return r.current; }).map(function (r) {
      var p = r.current.p;
      return "<div><b style=\"color:" + r.colors.flown + "\">" + escapeHtml(r.name) + "</b> x " + fmt(p[0], 2) +
        "  y " + fmt(p[1], 2) + "  z " + fmt(p[2], 2) + " m &middot; " + fmt(r.current.speed, 2) + " m/s</div>";
    });
    ui.hud.innerHTML = "<div class=\"fp-hud-time\">t = " + fmt(state.t, 2) + " s</div>" + lines.join("");
  }

  function escapeHtml(s) {
    return String(s).replace(/[&<>"']/g, function (c) {
      return { "&": "&amp;", "<": "&lt;", ">": "&gt;", "\"": "&quot;", "'": "&#39;" }[c];
    });
  }

  function legendRow(swatch, text) {
    return "<div class=\"fp-legend-row\">" + swatch + "<span>" + escapeHtml(text) + "</span></div>";
  }

  function lineSwatch(color, dashed, width) {
    return "<span class=\"fp-swatch fp-line" + (dashed ? " fp-dashed" : "") + "\" style=\"border-color:" + color +
      ";border-top-width:" + width + "px\"></span>";
  }

  function buildLegend() {
    var base = "rgb(" + OBSTACLE_RGB.join(",") + ")", rows = [];
    if (faces.length) { rows.push(legendRow("<span class=\"fp-swatch fp-box\" style=\"background:" + base + "\"></span>", "obstacles")); }
    scene.robots.forEach(function (r, i) {
      var c = robots[i].colors, who = scene.robots.length > 1 ? r.name + ": " : "";
      if (r.path) { rows.push(legendRow(lineSwatch(PATH_COLOR, true, 2), who + "search path")); }
      if (r.planned) { rows.push(legendRow(lineSwatch(c.planned, true, 2), who + "planned")); }
      if (r.flown) { rows.push(legendRow(lineSwatch(c.flown, false, 3), who + "flown")); }
      if (r.load) {
        rows.push(legendRow(lineSwatch(LOAD_COLOR, false, 2), who + "load (flown)"));
        rows.push(legendRow(lineSwatch(CABLE_COLOR, false, 1.5), who + "cable"));
      }
      if (r.estimate) { rows.push(legendRow(lineSwatch(ESTIMATE_COLOR, true, 2), who + "estimate")); }
      if (r.ellipses && r.ellipses.length) {
        var drawn = r.ellipse_scale && r.ellipse_scale !== 1 ? " (drawn \u00d7" + r.ellipse_scale + ")" : "";
        rows.push(legendRow(lineSwatch(ELLIPSE_COLOR, false, 2), who + "3-sigma uncertainty" + drawn));
      }
      if (robots[i].current) {
        var scale = robots[i].scale > 1 ? " (drawn \u00d7" + robots[i].scale + ")" : "";
        var icon = r.frame === "ground" ? "fp-ground" : "fp-quad";
        rows.push(legendRow("<span class=\"fp-swatch " + icon + "\"></span>", r.name + scale));
      }
    });
    scene.markers.forEach(function (m, i) {
      var color = MARKER_COLORS[i % MARKER_COLORS.length];
      rows.push(legendRow("<span class=\"fp-swatch fp-disc\" style=\"border-color:" + color + ";background:" +
        hexAlpha(color, 0.3) + "\"></span>", m.name));
    });
    ui.legend.innerHTML = rows.join("");
    ui.legend.hidden = rows.length === 0;
  }

  function resize() {
    var dpr = window.devicePixelRatio || 1, rect = canvas.getBoundingClientRect();
    var w = Math.max(1, Math.round(rect.width)), h = Math.max(1, Math.round(rect.height));
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    view.width = w;
    view.height = h;
  }

  function bindPointer() {
    var drag = null;
    canvas.addEventListener("pointerdown", function (ev) {
      drag = { x: ev.clientX, y: ev.clientY, pan: ev.button === 2 || ev.shiftKey };
      canvas.setPointerCapture(ev.pointerId);
      canvas.classList.add("dragging");
    });
    canvas.addEventListener("pointermove", function (ev) {
      if (!drag) { return; }
      var dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
      drag.x = ev.clientX; drag.y = ev.clientY;
      if (drag.pan) {
        var k = camera.distance / view.focal;
        for (var i = 0; i < 3; i++) { camera.target[i] += k * (-dx * view.r[i] + dy * view.u[i]); }
      } else {
        camera.azimuth -= 0.006 * dx;
        camera.elevation = Math.max(-1.5, Math.min(1.5, camera.elevation + 0.006 * dy));
      }
      requestRender();
    });
    var end = function () { drag = null; canvas.classList.remove("dragging"); };
    canvas.addEventListener("pointerup", end);
    canvas.addEventListener("pointercancel", end);
    canvas.addEventListener("contextmenu", function (ev) { ev.preventDefault(); });
    canvas.addEventListener("wheel", function (ev) {
      ev.preventDefault();
      camera.distance = Math.max(0.02 * diag, Math.min(20 * diag, camera.distance * Math.exp(0.0015 * ev.deltaY)));
      requestRender();
    }, { passive: false });
    canvas.addEventListener("dblclick", function () { fitCamera(); requestRender(); });
  }

  function bindControls() {
    ui.slider.min = String(timeRange[0]);
    ui.slider.max = String(timeRange[1]);
    ui.slider.step = "any";
    ui.slider.value = String(state.t);
    var still = timeRange[1] <= timeRange[0];
    ui.slider.disabled = still;
    ui.play.disabled = still;
    ui.slider.addEventListener("input", function () { setTimeValue(ui.slider.value); requestRender(); });
    ui.play.addEventListener("click", function () { if (state.playing) { pause(); } else { play(); } });
    ui.speed.addEventListener("change", function () { state.speed = Number(ui.speed.value) || 1; });
    ui.reset.addEventListener("click", function () { fitCamera(); requestRender(); });
    ui.seeThrough.addEventListener("click", function () { setSeeThrough(!state.seeThrough); });
    window.addEventListener("resize", function () { resize(); requestRender(); });
    window.addEventListener("keydown", function (ev) {
      var tag = ev.target && ev.target.tagName;
      if (tag === "INPUT" || tag === "SELECT" || (tag === "BUTTON" && ev.key === " ")) { return; }
      var step = (timeRange[1] - timeRange[0]) / 100;
      if (ev.key === " ") { ev.preventDefault(); if (state.playing) { pause(); } else { play(); } }
      if (ev.key === "ArrowRight" || ev.key === "ArrowLeft") {
        ev.preventDefault();
        setTimeValue(state.t + (ev.key === "ArrowRight" ? step : -step));
        requestRender();
      }
    });
  }

  function exposeHooks() {
    window.flatpilotViewer = {
      ready: true,
      timeRange: timeRange.slice(),
      setTime: function (t) { setTimeValue(t); render(); return state.t; },
      time: function () { return state.t; },
      play: play,
      pause: pause,
      isPlaying: function () { return state.playing; },
      vehiclePosition: function (i) {
        var r = robots[i || 0], ps = r ? pose(r, state.t) : null;
        return ps ? ps.p.slice() : null;
      },
      vehicleRotation: function (i) {
        var r = robots[i || 0], ps = r ? pose(r, state.t) : null;
        return ps ? ps.R.map(function (row) { return row.slice(); }) : null;
      },
      loadPosition: function (i) {
        var r = robots[i || 0], p = r ? loadAt(r, state.t) : null;
        return p ? p.slice() : null;
      },
      camera: function () { return { azimuth: camera.azimuth, elevation: camera.elevation, distance: camera.distance, target: camera.target.slice() }; },
      setCamera: function (c) {
        ["azimuth", "elevation", "distance"].forEach(function (k) { if (typeof c[k] === "number") { camera[k] = c[k]; } });
        if (c.target) { camera.target = c.target.slice(); }
        render();
      },
      setSeeThrough: function (on) { setSeeThrough(on); render(); },
      stats: function () { return { renders: state.renders, frameMs: state.frameMs, faces: faces.length }; },
      obstacleColor: OBSTACLE_RGB.slice()
    };
  }

  resize();
  fitCamera();
  bindPointer();
  bindControls();
  render();
  buildLegend();
  exposeHooks();
}());
