// graspd's viewer: a cloud and its grasps in WebGL, with no library, so the page works offline
// and exports as one file. Grasps are GPD's hand at the grasp's width: two fingers of the
// hand's depth along the approach, joined by the base, with a stub for the wrist.
"use strict";

(function () {
  const $ = (id) => document.getElementById(id);
  const canvas = $("view");
  const params = new URLSearchParams(location.search);
  const token = params.get("token");
  const embedded = $("graspd-scenes");

  // ---- small vector and matrix helpers (matrices column-major, as WebGL wants) ----------
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [
    a[1] * b[2] - a[2] * b[1],
    a[2] * b[0] - a[0] * b[2],
    a[0] * b[1] - a[1] * b[0],
  ];
  const norm = (a) => Math.hypot(a[0], a[1], a[2]);
  const unit = (a) => scale(a, 1 / (norm(a) || 1));

  function lookAt(eye, target, up) {
    const f = unit(sub(target, eye));
    const s = unit(cross(f, up));
    const u = cross(s, f);
    return [
      s[0], u[0], -f[0], 0,
      s[1], u[1], -f[1], 0,
      s[2], u[2], -f[2], 0,
      -dot(s, eye), -dot(u, eye), dot(f, eye), 1,
    ];
  }

  function perspective(fovy, aspect, near, far) {
    const t = 1 / Math.tan(fovy / 2);
    return [t / aspect, 0, 0, 0, 0, t, 0, 0, 0, 0, (far + near) / (near - far), -1,
      0, 0, (2 * far * near) / (near - far), 0];
  }

  function multiply(a, b) {
    const out = new Array(16).fill(0);
    for (let c = 0; c < 4; c++)
      for (let r = 0; r < 4; r++)
        for (let k = 0; k < 4; k++) out[c * 4 + r] += a[k * 4 + r] * b[c * 4 + k];
    return out;
  }

  function rotateAbout(v, axis, angle) {
    // Rodrigues: v rotated by angle about the unit axis.
    const c = Math.cos(angle), s = Math.sin(angle);
    return add(add(scale(v, c), scale(cross(axis, v), s)), scale(axis, dot(axis, v) * (1 - c)));
  }

  // ---- colours --------------------------------------------------------------------------
  // Grasps in warm-to-green (red: the lowest score shown, green: the highest), the cloud in
  // blue-greys, so the two never share a colour.
  const SCORE_STOPS = [[215, 48, 39], [253, 174, 97], [255, 255, 140], [102, 189, 99], [26, 152, 80]];
  function scoreColor(t) {
    t = Math.min(1, Math.max(0, t)) * (SCORE_STOPS.length - 1);
    const i = Math.min(SCORE_STOPS.length - 2, Math.floor(t));
    const f = t - i, a = SCORE_STOPS[i], b = SCORE_STOPS[i + 1];
    return [0, 1, 2].map((k) => (a[k] + (b[k] - a[k]) * f) / 255);
  }
  const HEIGHT_LOW = [0.17, 0.22, 0.36], HEIGHT_HIGH = [0.62, 0.78, 0.92];
  const BAR_M = 0.003; // the outline's bars: 3 mm thick
  const DEFAULT_SHOWN = 50; // the best 50 at first: 1,500 hands hide the cloud
  const PLANNED_COLOR = [0.2, 0.8, 0.3], CHOSEN_COLOR = [1, 1, 1];
  const REASON_COLORS = {
    width: [0.95, 0.6, 0.2], pad_span: [0.95, 0.6, 0.2], taper: [0.95, 0.6, 0.2],
    no_ik: [0.85, 0.25, 0.85], no_approach: [0.85, 0.25, 0.85], joint_limits: [0.7, 0.4, 0.95],
    gripper_collision: [0.9, 0.2, 0.2], closing_collision: [0.9, 0.2, 0.2],
    arm_collision: [0.75, 0.15, 0.3], pruned: [0.55, 0.55, 0.55],
  };
  const REASON_TEXT = {
    planned: "planned",
    width: "pruned: its width lies outside the gripper's range",
    pad_span: "pruned: the pads would span less of the cloud than the minimum width",
    taper: "pruned: wider past the pads' ends than between them",
    no_ik: "pruned: no IK solution at the grasp",
    joint_limits: "pruned: every IK solution lies within the joint-limit margin",
    gripper_collision: "pruned: the open gripper meets the cloud, table or tray",
    closing_collision: "pruned: the closing fingers meet the table or tray",
    no_approach: "pruned: no solution continues to the pre-grasp and the lift",
    arm_collision: "pruned: the arm meets the cloud, table, tray, body or itself",
    pruned: "pruned (the planner gave no reason)",
  };

  // ---- WebGL ----------------------------------------------------------------------------
  const gl = canvas.getContext("webgl", { antialias: true, preserveDrawingBuffer: true });
  if (!gl) {
    fail("This browser has WebGL turned off, and the viewer draws with it.");
    return;
  }

  function program(vs, fs) {
    const p = gl.createProgram();
    for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      gl.attachShader(p, s);
    }
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    return p;
  }

  const pointProgram = program(
    `attribute vec3 position; attribute vec3 color; uniform mat4 mvp; uniform float size;
     varying vec3 vColor;
     void main() { gl_Position = mvp * vec4(position, 1.0);
       gl_PointSize = clamp(size / gl_Position.w, 1.0, 16.0); vColor = color; }`,
    `precision mediump float; varying vec3 vColor;
     void main() { gl_FragColor = vec4(vColor, 1.0); }`
  );
  const meshProgram = program(
    `attribute vec3 position; attribute vec3 normal; attribute vec3 color; uniform mat4 mvp;
     uniform vec3 light; varying vec3 vColor;
     void main() { gl_Position = mvp * vec4(position, 1.0);
       float l = 0.55 + 0.45 * abs(dot(normalize(normal), light)); vColor = color * l; }`,
    `precision mediump float; varying vec3 vColor;
     void main() { gl_FragColor = vec4(vColor, 1.0); }`
  );

  function buffer(data) {
    const b = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, b);
    gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
    return b;
  }

  function attribute(prog, name, buf) {
    const loc = gl.getAttribLocation(prog, name);
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    gl.enableVertexAttribArray(loc);
    gl.vertexAttribPointer(loc, 3, gl.FLOAT, false, 0, 0);
    return loc;
  }

  // ---- state ----------------------------------------------------------------------------
  const state = {
    scene: null, // the page's JSON of one scene, decoded
    index: -1,
    listing: [],
    version: 0,
    points: null, pointColors: null, pointBuf: null, colorBuf: null,
    mesh: null, // {pos, nrm, col buffers, count}
    shown: [], // grasp indices drawn, best first
    selected: -1,
    camera: { target: [0, 0, 0], eye: [0, 0, 1], up: [0, 0, 1], fov: 0.8 },
    home: null,
    dirty: true,
    ready: false,
  };

  function b64(str, Type) {
    const bin = atob(str);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Type(bytes.buffer);
  }

  function fail(message) {
    const e = $("error");
    e.textContent = message;
    e.hidden = false;
    $("status").textContent = "";
  }

  // ---- the scene: cloud, up direction, framing --------------------------------------------
  function upOf(scene, pts) {
    // A cloud in a camera's optical frame (viewpoint at its origin, points ahead along +z)
    // has -y up; a robot's or a world frame has +z up.
    const vps = scene.viewpoints;
    const atOrigin = vps.length === 0 || norm(vps[0]) < 1e-6;
    let ahead = 0;
    const step = Math.max(1, Math.floor(pts.length / 3 / 2000));
    let n = 0;
    for (let i = 0; i < pts.length; i += 3 * step, n++) ahead += pts[i + 2] > 0 ? 1 : 0;
    return atOrigin && ahead > 0.95 * n ? [0, -1, 0] : [0, 0, 1];
  }

  function quantiles(values, lo, hi) {
    const s = Float64Array.from(values).sort();
    if (s.length === 0) return [0, 0];
    return [s[Math.floor(lo * (s.length - 1))], s[Math.floor(hi * (s.length - 1))]];
  }

  function frame(scene) {
    // Framed on the cloud's bulk (2-98% of its points on each axis), widened to every hand.
    const pts = state.points, g = scene.grasps, n = g.score.length, d = scene.hand.depth_m;
    const step = Math.max(1, Math.floor(pts.length / 3 / 20000));
    const box = [0, 1, 2].map((k) => {
      const vals = [];
      for (let i = k; i < pts.length; i += 3 * step) vals.push(pts[i]);
      let [lo, hi] = quantiles(vals, 0.02, 0.98);
      for (let j = 0; j < n; j++) {
        const p = g.position[3 * j + k], tip = p + d * g.rotation[9 * j + 3 * k];
        lo = Math.min(lo, p, tip);
        hi = Math.max(hi, p, tip);
      }
      return [lo, hi];
    });
    const center = box.map(([a, b]) => (a + b) / 2);
    const radius = Math.max(0.05, 0.5 * Math.hypot(...box.map(([a, b]) => b - a)));
    const up = upOf(scene, pts);
    let dir;
    if (scene.viewpoints.length) {
      // from the sensor, turned 25 degrees about the up axis so the depth shows
      dir = rotateAbout(unit(sub(scene.viewpoints[0], center)), up, 0.44);
    }
    else dir = unit(add(scale(up, 1.2), up[2] ? [0, -1, 0] : [0, 0, -1]));
    if (Math.abs(dot(dir, up)) > 0.999) dir = unit(add(dir, up[2] ? [0, -0.05, 0] : [0, 0, -0.05]));
    const dist = (1.1 * radius) / Math.sin(state.camera.fov / 2);
    return { target: center, eye: add(center, scale(dir, dist)), up, fov: state.camera.fov };
  }

  function setScene(scene) {
    state.scene = scene;
    state.points = b64(scene.points, Float32Array);
    const n = state.points.length / 3;
    state.pointColors = new Float32Array(3 * n);
    $("cloud-by").disabled = !scene.colors;
    $("cloud-by").value = scene.colors ? "color" : "height";
    if (state.pointBuf) gl.deleteBuffer(state.pointBuf);
    state.pointBuf = buffer(state.points);
    state.camera = frame(scene);
    state.home = { ...state.camera };
    colorCloud();
    const g = scene.grasps, count = g.score.length;
    const top = $("top");
    top.max = String(count);
    top.value = String(Math.min(count, DEFAULT_SHOWN));
    const scores = g.score;
    state.scoreRange = count ? [Math.min(...scores), Math.max(...scores)] : [0, 1];
    $("min-score").value = "0";
    $("color-by").disabled = !g.reason;
    if (!g.reason) $("color-by").value = "score";
    else if (scene.chosen >= 0) $("color-by").value = "plan";
    state.selected = scene.chosen >= 0 ? scene.chosen : -1;
    $("title").textContent = scene.title || document.title;
    updateGrasps();
    showInfo();
  }

  function colorCloud() {
    const scene = state.scene, pts = state.points, out = state.pointColors;
    const n = pts.length / 3;
    if ($("cloud-by").value === "color" && scene.colors) {
      const c = b64(scene.colors, Uint8Array);
      for (let i = 0; i < 3 * n; i++) out[i] = c[i] / 255;
    } else {
      const up = state.camera.up, h = new Float32Array(n);
      for (let i = 0; i < n; i++)
        h[i] = pts[3 * i] * up[0] + pts[3 * i + 1] * up[1] + pts[3 * i + 2] * up[2];
      const [lo, hi] = quantiles(h.filter((_, i) => i % Math.max(1, Math.floor(n / 20000)) === 0), 0.02, 0.98);
      for (let i = 0; i < n; i++) {
        const t = Math.min(1, Math.max(0, (h[i] - lo) / (hi - lo || 1)));
        for (let k = 0; k < 3; k++) out[3 * i + k] = HEIGHT_LOW[k] + (HEIGHT_HIGH[k] - HEIGHT_LOW[k]) * t;
      }
    }
    if (state.colorBuf) gl.deleteBuffer(state.colorBuf);
    state.colorBuf = buffer(out);
    state.dirty = true;
  }

  // ---- grasps as boxes ------------------------------------------------------------------
  function handBoxes(scene, j) {
    // The hand's outline as bars (centre, half extents along approach, binormal, axis) in the
    // grasp's frame: the fingers' middles at the grasp's width plus a finger width apart (their
    // inner faces at the width), the hand's depth long; the base joining them; the wrist.
    const h = scene.hand, w = scene.grasps.width[j], d = h.depth_m;
    const off = w / 2 + h.finger_width_m / 2, bar = BAR_M / 2;
    return [
      [[d / 2, off, 0], [d / 2, bar, bar]],
      [[d / 2, -off, 0], [d / 2, bar, bar]],
      [[-bar, 0, 0], [bar, off + bar, bar]],
      [[-0.015 - 2 * bar, 0, 0], [0.015, bar, bar]],
    ];
  }

  function graspFrame(scene, j) {
    const p = scene.grasps.position.slice(3 * j, 3 * j + 3);
    const r = scene.grasps.rotation.slice(9 * j, 9 * j + 9); // row-major
    const cols = [0, 1, 2].map((c) => [r[c], r[3 + c], r[6 + c]]);
    return { p, cols };
  }

  const CUBE_FACES = [
    [0, [1, 0, 0]], [0, [-1, 0, 0]], [1, [0, 1, 0]], [1, [0, -1, 0]], [2, [0, 0, 1]], [2, [0, 0, -1]],
  ];

  function graspColor(j) {
    const scene = state.scene, g = scene.grasps;
    if (j === state.selected) return CHOSEN_COLOR;
    if ($("color-by").value === "plan" && g.reason) {
      const r = g.reason[j];
      return r === "planned" ? PLANNED_COLOR : REASON_COLORS[r] || REASON_COLORS.pruned;
    }
    const [lo, hi] = state.colorRange;
    return scoreColor(hi > lo ? (g.score[j] - lo) / (hi - lo) : 1);
  }

  function updateGrasps() {
    const scene = state.scene, g = scene.grasps, count = g.score.length;
    const [lo, hi] = state.scoreRange;
    const minScore = lo + ((hi - lo) * Number($("min-score").value)) / 1000;
    const top = Number($("top").value);
    const order = [...Array(count).keys()].sort((a, b) => g.score[b] - g.score[a]);
    state.shown = order.filter((j) => g.score[j] >= minScore - 1e-12).slice(0, top);
    // colours span the scores shown, so the best 50 of 1,500 are not all one green
    const shownScores = state.shown.map((j) => g.score[j]);
    state.colorRange = shownScores.length ? [Math.min(...shownScores), Math.max(...shownScores)] : [lo, hi];
    if (state.selected >= 0 && !state.shown.includes(state.selected) && state.selected !== scene.chosen) {
      state.selected = -1; // hidden by a slider: its details go too
      showInfo();
    }
    if (scene.chosen >= 0 && !state.shown.includes(scene.chosen)) state.shown.push(scene.chosen);
    $("min-score-value").textContent = minScore.toFixed(3);
    $("top-value").textContent = `${Math.min(top, count)}`;
    const pos = [], nrm = [], col = [];
    for (const j of state.shown) {
      const { p, cols } = graspFrame(scene, j);
      const color = graspColor(j);
      for (const [c, e] of handBoxes(scene, j)) {
        const centre = add(p, add(add(scale(cols[0], c[0]), scale(cols[1], c[1])), scale(cols[2], c[2])));
        for (const [axis, n] of CUBE_FACES) {
          // the face's four corners, two triangles
          const sgn = n[axis];
          const others = [0, 1, 2].filter((k) => k !== axis);
          const corner = (a, b) => {
            const local = [0, 0, 0];
            local[axis] = sgn * e[axis];
            local[others[0]] = a * e[others[0]];
            local[others[1]] = b * e[others[1]];
            return add(centre, add(add(scale(cols[0], local[0]), scale(cols[1], local[1])), scale(cols[2], local[2])));
          };
          const worldN = add(add(scale(cols[0], n[0]), scale(cols[1], n[1])), scale(cols[2], n[2]));
          for (const [a, b] of [[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]]) {
            pos.push(...corner(a, b));
            nrm.push(...worldN);
            col.push(...color);
          }
        }
      }
    }
    if (state.mesh) for (const b of ["pos", "nrm", "col"]) gl.deleteBuffer(state.mesh[b]);
    state.mesh = {
      pos: buffer(new Float32Array(pos)),
      nrm: buffer(new Float32Array(nrm)),
      col: buffer(new Float32Array(col)),
      count: pos.length / 3,
    };
    legend();
    const total = scene.point_count, drawn = state.points.length / 3;
    $("status").textContent =
      `${total.toLocaleString()} points` + (drawn < total ? ` (${drawn.toLocaleString()} drawn)` : "") +
      `, ${state.shown.length} of ${count} grasps shown` + (scene.frame_id ? `, frame ${scene.frame_id}` : "");
    state.dirty = true;
  }

  function legend() {
    const el = $("legend"), scene = state.scene;
    if ($("color-by").value === "plan" && scene.grasps.reason) {
      const chip = (c, t) => `<span style="color:rgb(${c.map((v) => Math.round(255 * v))})">&#9632;</span> ${t}`;
      el.innerHTML = [chip(PLANNED_COLOR, "planned"), chip(REASON_COLORS.gripper_collision, "collision"),
        chip(REASON_COLORS.no_ik, "IK"), chip(REASON_COLORS.width, "width"),
        chip(REASON_COLORS.joint_limits, "limits")].join(" &nbsp;");
      return;
    }
    const stops = SCORE_STOPS.map((c) => `rgb(${c})`).join(",");
    const [lo, hi] = state.colorRange;
    el.innerHTML = `<div class="bar" style="background:linear-gradient(to right,${stops})"></div>` +
      `<div class="ends"><span>score ${lo.toFixed(3)}</span><span>${hi.toFixed(3)}</span></div>`;
  }

  // ---- drawing --------------------------------------------------------------------------
  function matrices() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.floor(canvas.clientWidth * dpr));
    const h = Math.max(1, Math.floor(canvas.clientHeight * dpr));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    const c = state.camera, dist = norm(sub(c.eye, c.target));
    const proj = perspective(c.fov, w / h, dist / 200, dist * 20);
    const view = lookAt(c.eye, c.target, c.up);
    return { mvp: multiply(proj, view), w, h, proj, view };
  }

  function draw() {
    if (!state.scene) return;
    const { mvp, w, h, proj } = matrices();
    gl.viewport(0, 0, w, h);
    gl.clearColor(0.082, 0.094, 0.114, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(pointProgram);
    gl.uniformMatrix4fv(gl.getUniformLocation(pointProgram, "mvp"), false, mvp);
    // the slider's size in millimetres, as pixels at the point's distance
    const mm = Number($("point-size").value) * 0.001;
    gl.uniform1f(gl.getUniformLocation(pointProgram, "size"), mm * proj[5] * h * 0.5);
    const a1 = attribute(pointProgram, "position", state.pointBuf);
    const a2 = attribute(pointProgram, "color", state.colorBuf);
    gl.drawArrays(gl.POINTS, 0, state.points.length / 3);
    gl.disableVertexAttribArray(a1);
    gl.disableVertexAttribArray(a2);
    if (state.mesh.count) {
      gl.useProgram(meshProgram);
      gl.uniformMatrix4fv(gl.getUniformLocation(meshProgram, "mvp"), false, mvp);
      gl.uniform3fv(gl.getUniformLocation(meshProgram, "light"), unit(sub(state.camera.eye, state.camera.target)));
      const b = ["position", "normal", "color"].map((name, i) =>
        attribute(meshProgram, name, state.mesh[["pos", "nrm", "col"][i]]));
      gl.drawArrays(gl.TRIANGLES, 0, state.mesh.count);
      b.forEach((loc) => gl.disableVertexAttribArray(loc));
    }
    $("point-size-value").textContent = `${$("point-size").value} mm`;
  }

  function loop() {
    if (state.dirty) {
      state.dirty = false;
      draw();
    }
    requestAnimationFrame(loop);
  }

  // ---- picking: the ray through the pixel against each shown grasp's boxes ----------------
  function ray(x, y) {
    const c = state.camera, rect = canvas.getBoundingClientRect();
    const f = unit(sub(c.target, c.eye)), s = unit(cross(f, c.up)), u = cross(s, f);
    const t = Math.tan(c.fov / 2), aspect = rect.width / rect.height;
    const nx = (2 * (x - rect.left)) / rect.width - 1, ny = 1 - (2 * (y - rect.top)) / rect.height;
    return { o: c.eye, d: unit(add(f, add(scale(s, nx * t * aspect), scale(u, ny * t)))) };
  }

  function pick(x, y) {
    const { o, d } = ray(x, y), scene = state.scene;
    let best = -1, bestT = Infinity;
    for (const j of state.shown) {
      const { p, cols } = graspFrame(scene, j);
      for (const [c, e] of handBoxes(scene, j)) {
        const centre = add(p, add(add(scale(cols[0], c[0]), scale(cols[1], c[1])), scale(cols[2], c[2])));
        const ol = cols.map((col) => dot(col, sub(o, centre))), dl = cols.map((col) => dot(col, d));
        let t0 = -Infinity, t1 = Infinity;
        for (let k = 0; k < 3; k++) {
          const pad = e[k] + 0.002; // 2 mm of slack: a thin finger is still easy to hit
          if (Math.abs(dl[k]) < 1e-12) {
            if (Math.abs(ol[k]) > pad) { t0 = Infinity; break; }
          } else {
            let a = (-pad - ol[k]) / dl[k], b = (pad - ol[k]) / dl[k];
            if (a > b) [a, b] = [b, a];
            t0 = Math.max(t0, a); t1 = Math.min(t1, b);
          }
        }
        if (t0 <= t1 && t1 > 0 && t0 < bestT) { bestT = Math.max(t0, 0); best = j; }
      }
    }
    return best;
  }

  function fmt(v, digits = 3) {
    return "(" + v.map((x) => x.toFixed(digits)).join(", ") + ")";
  }

  function showInfo() {
    const el = $("grasp-info"), scene = state.scene, j = state.selected;
    const lines = [];
    if (scene.info && scene.info.outcome) {
      const i = scene.info;
      lines.push(`attempt: ${i.outcome}` + (i.failure_cause ? ` (${i.failure_cause})` : "") +
        (i.object_name ? ` on ${i.object_name}` : ""));
    }
    if (j < 0) {
      lines.push("Click a grasp to see its score, width, pose and plan.");
      el.textContent = lines.join("\n");
      el.dataset.grasp = "";
      return;
    }
    const g = scene.grasps, { p, cols } = graspFrame(scene, j);
    lines.push(`grasp ${j + 1} of ${g.score.length}${j === scene.chosen ? " (executed)" : ""}`);
    lines.push(`score ${g.score[j].toFixed(4)}`);
    lines.push(`width ${(100 * g.width[j]).toFixed(2)} cm`);
    lines.push(`position ${fmt(p)} m`);
    lines.push(`approach ${fmt(cols[0])}`);
    lines.push(`closing  ${fmt(cols[1])}`);
    if (g.reason) {
      lines.push(`plan: ${REASON_TEXT[g.reason[j]] || "pruned: " + g.reason[j]}`);
      if (g.utility && g.utility[j] !== null) lines.push(`utility ${g.utility[j].toFixed(4)}`);
    }
    el.textContent = lines.join("\n");
    el.dataset.grasp = String(j);
  }

  function select(j) {
    state.selected = j;
    updateGrasps();
    showInfo();
  }

  // ---- camera controls ------------------------------------------------------------------
  let drag = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, pan: e.button === 2 || e.shiftKey };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag || !state.scene) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX; drag.y = e.clientY;
    const c = state.camera;
    const offset = sub(c.eye, c.target), f = unit(scale(offset, -1));
    const s = unit(cross(f, c.up));
    if (drag.pan) {
      const k = (norm(offset) * 2 * Math.tan(c.fov / 2)) / canvas.clientHeight;
      const u = cross(s, f), move = add(scale(s, -dx * k), scale(u, dy * k));
      c.eye = add(c.eye, move); c.target = add(c.target, move);
    } else {
      let o = rotateAbout(offset, c.up, -dx * 0.006);
      const s2 = unit(cross(unit(scale(o, -1)), c.up));
      const tilted = rotateAbout(o, s2, -dy * 0.006);
      if (Math.abs(dot(unit(tilted), c.up)) < 0.995) o = tilted;
      c.eye = add(c.target, o);
    }
    state.dirty = true;
  });
  canvas.addEventListener("pointerup", (e) => {
    if (drag && Math.hypot(e.clientX - drag.x0, e.clientY - drag.y0) < 4 && state.scene) {
      select(pick(e.clientX, e.clientY));
    }
    drag = null;
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const c = state.camera, k = Math.exp(e.deltaY * 0.001);
    c.eye = add(c.target, scale(sub(c.eye, c.target), k));
    state.dirty = true;
  }, { passive: false });
  window.addEventListener("resize", () => (state.dirty = true));

  for (const id of ["min-score", "top", "color-by"]) $(id).addEventListener("input", () => state.scene && updateGrasps());
  $("point-size").addEventListener("input", () => (state.dirty = true));
  $("cloud-by").addEventListener("input", () => state.scene && colorCloud());
  $("reset-view").addEventListener("click", () => {
    if (state.home) { state.camera = { ...state.home }; state.dirty = true; }
  });

  // ---- scenes: embedded, or from the server (polled while a run goes on) -----------------
  function api(path) {
    const url = path + (token ? `?token=${encodeURIComponent(token)}` : "");
    return fetch(url).then((r) => {
      if (!r.ok) return r.json().then((b) => { throw new Error(b.error || r.statusText); });
      return r.json();
    });
  }

  const embeddedData = embedded ? JSON.parse(embedded.textContent) : null;

  function fillSelector(listing) {
    const sel = $("scene");
    while (sel.options.length < listing.length) {
      const s = listing[sel.options.length];
      const o = document.createElement("option");
      o.value = String(sel.options.length);
      o.textContent = s.label;
      sel.appendChild(o);
    }
    $("scene-row").hidden = listing.length < 2 && !state.live;
  }

  function load(index) {
    if (index < 0 || index >= state.listing.length) return Promise.resolve();
    state.index = index;
    $("scene").value = String(index);
    const got = embeddedData ? Promise.resolve(embeddedData.scenes[index].scene) : api(`/api/scenes/${index}`);
    return got.then((scene) => {
      setScene(scene);
      draw();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
      state.readyMs = performance.now();
      state.ready = true;
    }).catch((e) => fail(`scene ${index}: ${e.message}`));
  }

  $("scene").addEventListener("input", () => load(Number($("scene").value)));
  $("prev").addEventListener("click", () => load(state.index - 1));
  $("next").addEventListener("click", () => load(state.index + 1));

  function poll() {
    api("/api/scenes").then((listing) => {
      const grew = listing.version > state.version;
      state.version = listing.version;
      state.listing = listing.scenes;
      fillSelector(state.listing);
      if (grew && state.index < 0) load(state.live ? state.listing.length - 1 : 0);
      else if (grew && $("follow").checked) load(state.listing.length - 1);
      if (!state.listing.length) $("status").textContent = "waiting for the first scene...";
    }).catch((e) => fail(`the viewer's server: ${e.message}`))
      .finally(() => state.live && setTimeout(poll, 1500));
  }

  if (embeddedData) {
    state.listing = embeddedData.scenes.map((s, i) => ({ index: i, label: s.label }));
    fillSelector(state.listing);
    load(0);
  } else {
    api("/api/scenes").then((listing) => {
      state.live = !!listing.live;
      $("follow-row").hidden = !state.live;
      if (listing.title) { document.title = listing.title; $("title").textContent = listing.title; }
      poll();
    }).catch((e) => fail(`the viewer's server: ${e.message}`));
  }
  requestAnimationFrame(loop);

  // What a test (or a user's script) can ask of the page.
  window.graspdViewer = {
    get ready() { return state.ready; },
    get shown() { return state.shown.slice(); },
    get selected() { return state.selected; },
    get sceneIndex() { return state.index; },
    get camera() { return JSON.parse(JSON.stringify(state.camera)); },
    load,
    select,
    // When the first scene was drawn (ms since the page began to load).
    get readyMs() { return state.readyMs; },
    // The median time of n redraws (ms): what turning the view costs per frame.
    timeDraw(n) {
      const times = [];
      const pixel = new Uint8Array(4);
      for (let i = 0; i < n; i++) {
        const t = performance.now();
        draw();
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel); // waits for the frame
        times.push(performance.now() - t);
      }
      return times.sort((a, b) => a - b)[Math.floor(n / 2)];
    },
    // Where on the page (CSS pixels) the middle of grasp j's base is drawn.
    screenPosition(j) {
      const { mvp } = matrices(), { p, cols } = graspFrame(state.scene, j);
      const q = add(p, scale(cols[0], -state.scene.hand.finger_width_m / 2));
      const v = [0, 1, 2, 3].map((r) => mvp[r] * q[0] + mvp[4 + r] * q[1] + mvp[8 + r] * q[2] + mvp[12 + r]);
      const rect = canvas.getBoundingClientRect();
      return [rect.left + ((v[0] / v[3] + 1) / 2) * rect.width, rect.top + ((1 - v[1] / v[3]) / 2) * rect.height];
    },
  };
})();
