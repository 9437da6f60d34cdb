// The spacetime viewer: one mesh sequence, or two compared, played in WebGL2.
//
// The page (written by spacetime_viz::viewer_html) holds its data in
// <script id="spacetime-data" type="application/json">: frame times, the triangles, and
// per sequence every frame's positions as base64 little-endian float32, centred on and
// scaled to the unit sphere around every frame's bounding box (`scale` is the radius in
// the sequence's units, for the displacement legend). No network, no third-party code.
//
// The first half of this file is pure functions (matrices, normals, colours, playback
// time); node's test runner checks them (crates/viz/viewer/tests/unit.test.cjs). The
// second half draws and handles input; the browser test drives it.
"use strict";

// ---------------------------------------------------------------- pure functions

/** Bytes of a base64 string. */
function decodeBase64(text) {
  const raw = atob(text);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  return bytes;
}

/** A Float32Array of base64 little-endian float32 values. */
function decodeFloat32(text) {
  return new Float32Array(decodeBase64(text).buffer);
}

/** A Uint32Array of base64 little-endian u32 values. */
function decodeUint32(text) {
  return new Uint32Array(decodeBase64(text).buffer);
}

/** Column-major 4x4 product a * b. */
function multiply(a, b) {
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++)
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
  return out;
}

/** OpenGL's perspective projection: vertical field of view `fovy` (radians). */
function perspective(fovy, aspect, near, far) {
  const f = 1 / Math.tan(fovy / 2);
  const out = new Float32Array(16);
  out[0] = f / aspect;
  out[5] = f;
  out[10] = (far + near) / (near - far);
  out[11] = -1;
  out[14] = (2 * far * near) / (near - far);
  return out;
}

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function normalise(a) { const n = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }

/** The view matrix of a camera at `eye` looking at `target`, `up` upwards. */
function lookAt(eye, target, up) {
  const z = normalise(sub(eye, target));
  const x = normalise(cross(up, z));
  const y = cross(z, x);
  return new Float32Array([
    x[0], y[0], z[0], 0,
    x[1], y[1], z[1], 0,
    x[2], y[2], z[2], 0,
    -dot(x, eye), -dot(y, eye), -dot(z, eye), 1,
  ]);
}

/** The eye of an orbit camera: `yaw` about +y, `pitch` above the xz-plane. */
function orbitEye(cam) {
  const cp = Math.cos(cam.pitch);
  return [
    cam.target[0] + cam.distance * cp * Math.sin(cam.yaw),
    cam.target[1] + cam.distance * Math.sin(cam.pitch),
    cam.target[2] + cam.distance * cp * Math.cos(cam.yaw),
  ];
}

/** The camera's right and up directions (for panning). */
function orbitAxes(cam) {
  const z = normalise(sub(orbitEye(cam), cam.target));
  const x = normalise(cross([0, 1, 0], z));
  return { right: x, up: cross(z, x) };
}

/** Vertical field of view of every view (radians). */
const FOVY = Math.PI / 6;

/**
 * An orbit camera whose view holds the unit sphere at aspect `aspect` (width / height),
 * seen from a little above and to the side.
 */
function framingCamera(aspect) {
  const half = Math.min(FOVY / 2, Math.atan(Math.tan(FOVY / 2) * aspect));
  return { target: [0, 0, 0], distance: 1.08 / Math.sin(half), yaw: 0.6, pitch: 0.35 };
}

/** Projection times view of `cam` at `aspect`. */
function viewProjection(cam, aspect) {
  const near = Math.max(cam.distance - 2, cam.distance * 0.01);
  return multiply(perspective(FOVY, aspect, near, cam.distance + 2), lookAt(orbitEye(cam), cam.target, [0, 1, 0]));
}

/**
 * Area-weighted vertex normals of `v` vertices at `positions[offset ..]` (xyz triples):
 * the sum of the (unnormalised) face normals around each vertex, normalised.
 */
function vertexNormals(positions, offset, faces, v, out) {
  out.fill(0);
  for (let f = 0; f < faces.length; f += 3) {
    const a = faces[f], b = faces[f + 1], c = faces[f + 2];
    const pa = offset + 3 * a, pb = offset + 3 * b, pc = offset + 3 * c;
    const ux = positions[pb] - positions[pa], uy = positions[pb + 1] - positions[pa + 1], uz = positions[pb + 2] - positions[pa + 2];
    const wx = positions[pc] - positions[pa], wy = positions[pc + 1] - positions[pa + 1], wz = positions[pc + 2] - positions[pa + 2];
    const nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
    for (const i of [a, b, c]) { out[3 * i] += nx; out[3 * i + 1] += ny; out[3 * i + 2] += nz; }
  }
  for (let i = 0; i < v; i++) {
    const n = Math.hypot(out[3 * i], out[3 * i + 1], out[3 * i + 2]);
    if (n > 0) { out[3 * i] /= n; out[3 * i + 1] /= n; out[3 * i + 2] /= n; }
  }
  return out;
}

/** Viridis at 9 evenly spaced stops (as spacetime_viz::viridis), sRGB in [0, 1]. */
const VIRIDIS = [
  [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
];

/** Viridis of `t` in [0, 1] (clamped), components in [0, 1]. */
function viridis(t) {
  const x = Math.min(Math.max(t, 0), 1) * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(x), VIRIDIS.length - 2);
  const f = x - i;
  return [0, 1, 2].map((k) => (VIRIDIS[i][k] * (1 - f) + VIRIDIS[i + 1][k] * f) / 255);
}

/** A CSS gradient of viridis, left (0) to right (1). */
function viridisGradient() {
  const stops = VIRIDIS.map((c, i) => `rgb(${c[0]},${c[1]},${c[2]}) ${(100 * i) / (VIRIDIS.length - 1)}%`);
  return `linear-gradient(to right, ${stops.join(", ")})`;
}

/** The frame shown at time `t`: the last frame whose time is at most `t` (frame 0 before). */
function frameAt(times, t) {
  let lo = 0, hi = times.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (times[mid] <= t) lo = mid; else hi = mid - 1;
  }
  return lo;
}

/** `#frame=N&paused=1` as `{frame, paused}` (`frame` null where absent or not a number). */
function parseFragment(hash) {
  const params = new URLSearchParams(hash.replace(/^#/, ""));
  const n = params.get("frame");
  const frame = n !== null && /^\d+$/.test(n) ? Number(n) : null;
  const p = params.get("paused");
  return { frame, paused: p === "1" || p === "true" };
}

/** Each edge of the triangles once, as pairs of vertex indices. */
function uniqueEdges(faces) {
  const seen = new Set();
  const out = [];
  for (let f = 0; f < faces.length; f += 3)
    for (let e = 0; e < 3; e++) {
      const a = faces[f + e], b = faces[f + ((e + 1) % 3)];
      const lo = Math.min(a, b), hi = Math.max(a, b);
      const key = lo * 4294967296 + hi;
      if (!seen.has(key)) { seen.add(key); out.push(lo, hi); }
    }
  return Uint32Array.from(out);
}

/** A number in at most 4 significant digits. */
function compact(x) {
  return Number.isInteger(x) && Math.abs(x) < 1e6 ? String(x) : Number(x.toPrecision(4)).toString();
}

const pure = {
  decodeBase64, decodeFloat32, decodeUint32, multiply, perspective, lookAt, orbitEye, orbitAxes, framingCamera,
  viewProjection, vertexNormals, viridis, viridisGradient, frameAt, parseFragment, uniqueEdges, compact, FOVY,
};
if (typeof module !== "undefined") module.exports = pure;

// ---------------------------------------------------------------- the page

const VERTEX_SHADER = `#version 300 es
uniform mat4 u_mvp;
in vec3 a_position;
in vec3 a_normal;
in vec3 a_colour;
out vec3 v_normal;
out vec3 v_colour;
void main() {
  v_normal = a_normal;
  v_colour = a_colour;
  gl_Position = u_mvp * vec4(a_position, 1.0);
}`;

// Lambert shading under a light at the eye, both sides lit.
const FRAGMENT_SHADER = `#version 300 es
precision highp float;
uniform vec3 u_light;
uniform float u_lit;
in vec3 v_normal;
in vec3 v_colour;
out vec4 colour;
void main() {
  float lambert = abs(dot(normalize(v_normal), u_light));
  colour = vec4(v_colour * mix(1.0, 0.2 + 0.8 * lambert, u_lit), 1.0);
}`;

const GREY = [0.78, 0.78, 0.8];
const EDGE = [0.12, 0.12, 0.14];

function compile(gl, vs, fs) {
  const program = gl.createProgram();
  for (const [type, source] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const shader = gl.createShader(type);
    gl.shaderSource(shader, source);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(shader));
    gl.attachShader(program, shader);
  }
  gl.bindAttribLocation(program, 0, "a_position");
  gl.bindAttribLocation(program, 1, "a_normal");
  gl.bindAttribLocation(program, 2, "a_colour");
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
  return program;
}

/** One mesh on the GPU: dynamic positions, normals and colours, static triangles and edges. */
class GpuMesh {
  constructor(gl, faces, edges, v) {
    this.gl = gl;
    this.v = v;
    this.vao = gl.createVertexArray();
    gl.bindVertexArray(this.vao);
    this.buffers = [0, 1, 2].map((slot) => {
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, 12 * v, gl.DYNAMIC_DRAW);
      gl.enableVertexAttribArray(slot);
      gl.vertexAttribPointer(slot, 3, gl.FLOAT, false, 0, 0);
      return b;
    });
    this.triangles = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.triangles);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, faces, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    this.edgeVao = gl.createVertexArray();
    gl.bindVertexArray(this.edgeVao);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers[0]);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    this.edges = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.edges);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, edges, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    this.nTriangleIndices = faces.length;
    this.nEdgeIndices = edges.length;
  }

  upload(slot, data) {
    const gl = this.gl;
    gl.bindBuffer(gl.ARRAY_BUFFER, this.buffers[slot]);
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, data);
  }
}

/** The viewer of the data in the page; `window.spacetimeViewer` for tests. */
class Viewer {
  constructor(data) {
    this.data = data;
    this.k = data.times.length;
    this.v = data.vertices;
    this.faces = decodeUint32(data.faces);
    this.edges = uniqueEdges(this.faces);
    this.sequences = data.sequences.map((s) => ({ name: s.name, positions: decodeFloat32(s.positions) }));
    this.compare = this.sequences.length === 2;
    this.colour = data.colour;
    this.frame = 0;
    this.playing = true;
    this.showEdges = false;
    this.layout = "side-by-side";
    this.speed = 1;
    this.clock = data.times[0];
    this.dirty = true;
    this.canvas = document.getElementById("view");
    const gl = this.canvas.getContext("webgl2", { antialias: false, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL2");
    this.gl = gl;
    this.program = compile(gl, VERTEX_SHADER, FRAGMENT_SHADER);
    this.uniforms = {
      mvp: gl.getUniformLocation(this.program, "u_mvp"),
      light: gl.getUniformLocation(this.program, "u_light"),
      lit: gl.getUniformLocation(this.program, "u_lit"),
    };
    this.meshes = this.sequences.map(() => new GpuMesh(gl, this.faces, this.edges, this.v));
    this.normals = new Float32Array(3 * this.v);
    this.colours = new Float32Array(3 * this.v);
    this.resize();
    this.camera = framingCamera(this.aspect());
    this.bindControls();
    this.applyFragment();
    this.drawPlot();
    requestAnimationFrame((t) => this.tick(t));
  }

  /** The viewports, `[x, y, width, height]` in canvas pixels, y from the bottom. */
  viewports() {
    const w = this.canvas.width, h = this.canvas.height;
    if (this.compare && this.layout === "side-by-side") {
      const half = Math.floor(w / 2);
      return [[0, 0, half, h], [half, 0, w - half, h]];
    }
    return [[0, 0, w, h]];
  }

  aspect() {
    const [, , w, h] = this.viewports()[0];
    return w / h;
  }

  resize() {
    const rect = this.canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.max(1, Math.round(rect.width * ratio));
    this.canvas.height = Math.max(1, Math.round(rect.height * ratio));
    this.dirty = true;
  }

  /** Shows frame `k` (clamped), pausing or not. */
  setFrame(k, pause) {
    this.frame = Math.min(Math.max(Math.round(k), 0), this.k - 1);
    this.clock = this.data.times[this.frame];
    if (pause) this.playing = false;
    this.dirty = true;
    this.updateControls();
  }

  applyFragment() {
    const f = parseFragment(window.location.hash);
    if (f.paused) this.playing = false;
    if (f.frame !== null) this.setFrame(f.frame, f.paused);
    this.updateControls();
  }

  /** Uploads frame `frame` of every sequence: positions, normals, colours. */
  upload() {
    const offset = 3 * this.v * this.frame;
    const first = this.sequences[0].positions;
    this.sequences.forEach((s, i) => {
      const mesh = this.meshes[i];
      const p = s.positions.subarray(offset, offset + 3 * this.v);
      mesh.upload(0, p);
      mesh.upload(1, vertexNormals(s.positions, offset, this.faces, this.v, this.normals));
      const coloured = this.colour === "displacement" && (this.compare ? i === 1 : true);
      for (let j = 0; j < this.v; j++) {
        let c = GREY;
        if (coloured) {
          // Displacement from the first sequence (compare) or from frame 0 (motion).
          const base = this.compare ? offset : 0;
          const d = Math.hypot(
            p[3 * j] - first[base + 3 * j], p[3 * j + 1] - first[base + 3 * j + 1], p[3 * j + 2] - first[base + 3 * j + 2]);
          c = viridis(this.data.displacement.range > 0 ? (d * this.data.scale) / this.data.displacement.range : 0);
        }
        this.colours.set(c, 3 * j);
      }
      mesh.upload(2, this.colours);
    });
  }

  draw() {
    const gl = this.gl;
    this.upload();
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.SCISSOR_TEST);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.useProgram(this.program);
    const eye = normalise(sub(orbitEye(this.camera), this.camera.target));
    gl.uniform3fv(this.uniforms.light, eye);
    const views = this.viewports();
    const overlay = this.compare && this.layout === "overlay";
    views.forEach((vp, i) => {
      gl.viewport(vp[0], vp[1], vp[2], vp[3]);
      gl.uniformMatrix4fv(this.uniforms.mvp, false, viewProjection(this.camera, vp[2] / vp[3]));
      const drawn = overlay ? [1] : [i];
      for (const m of drawn) this.drawMesh(this.meshes[m], this.showEdges);
      if (overlay) this.drawEdges(this.meshes[0]);
    });
  }

  drawMesh(mesh, edges) {
    const gl = this.gl;
    gl.uniform1f(this.uniforms.lit, 1);
    gl.enable(gl.POLYGON_OFFSET_FILL);
    gl.polygonOffset(1, 1);
    gl.bindVertexArray(mesh.vao);
    gl.drawElements(gl.TRIANGLES, mesh.nTriangleIndices, gl.UNSIGNED_INT, 0);
    gl.disable(gl.POLYGON_OFFSET_FILL);
    if (edges) this.drawEdges(mesh);
  }

  drawEdges(mesh) {
    const gl = this.gl;
    gl.uniform1f(this.uniforms.lit, 0);
    gl.bindVertexArray(mesh.edgeVao);
    gl.vertexAttrib3f(1, 0, 0, 1);
    gl.vertexAttrib3fv(2, EDGE);
    gl.drawElements(gl.LINES, mesh.nEdgeIndices, gl.UNSIGNED_INT, 0);
    gl.bindVertexArray(null);
  }

  tick(now) {
    if (this.last !== undefined && this.playing && this.k > 1) {
      const times = this.data.times;
      this.clock += ((now - this.last) / 1000) * this.speed;
      const span = times[this.k - 1] - times[0];
      // Loop, holding the last frame for one mean frame step.
      const hold = span / (this.k - 1);
      if (this.clock > times[this.k - 1] + hold) this.clock = times[0];
      const k = frameAt(times, this.clock);
      if (k !== this.frame) { this.frame = k; this.dirty = true; this.updateControls(); }
    }
    this.last = now;
    if (this.dirty) { this.draw(); this.dirty = false; }
    requestAnimationFrame((t) => this.tick(t));
  }

  updateControls() {
    const t = this.data.times[this.frame];
    const label = document.getElementById("frame-label");
    label.textContent = `frame ${this.frame} of ${this.k} · t = ${compact(t)} · ${this.v} vertices · ${this.faces.length / 3} faces`;
    label.dataset.frame = String(this.frame);
    document.getElementById("slider").value = String(this.frame);
    document.getElementById("play").textContent = this.playing ? "pause" : "play";
    this.drawPlot();
  }

  /** Mean and max displacement per frame, a cursor at the current frame. */
  drawPlot() {
    const canvas = document.getElementById("plot");
    if (!canvas || !this.data.displacement.mean) return;
    const ctx = canvas.getContext("2d");
    const { mean, max, range } = this.data.displacement;
    const w = canvas.width, h = canvas.height, pad = 6;
    ctx.clearRect(0, 0, w, h);
    const x = (k) => pad + ((w - 2 * pad) * k) / Math.max(this.k - 1, 1);
    const y = (d) => h - pad - ((h - 2 * pad) * d) / (range || 1);
    for (const [series, colour] of [[max, "#c0392b"], [mean, "#2c3e94"]]) {
      ctx.strokeStyle = colour;
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      series.forEach((d, k) => (k ? ctx.lineTo(x(k), y(d)) : ctx.moveTo(x(k), y(d))));
      ctx.stroke();
    }
    ctx.strokeStyle = "#000";
    ctx.beginPath();
    ctx.moveTo(x(this.frame), pad);
    ctx.lineTo(x(this.frame), h - pad);
    ctx.stroke();
  }

  bindControls() {
    const slider = document.getElementById("slider");
    slider.max = String(this.k - 1);
    slider.addEventListener("input", () => this.setFrame(Number(slider.value), true));
    document.getElementById("play").addEventListener("click", () => this.togglePlay());
    document.getElementById("prev").addEventListener("click", () => this.setFrame(this.frame - 1, true));
    document.getElementById("next").addEventListener("click", () => this.setFrame(this.frame + 1, true));
    document.getElementById("edges").addEventListener("change", (e) => { this.showEdges = e.target.checked; this.dirty = true; });
    document.getElementById("speed").addEventListener("change", (e) => { this.speed = Number(e.target.value); });
    const layout = document.getElementById("layout");
    if (layout) layout.addEventListener("change", (e) => { this.layout = e.target.value; this.dirty = true; });
    window.addEventListener("hashchange", () => this.applyFragment());
    window.addEventListener("resize", () => this.resize());
    window.addEventListener("keydown", (e) => {
      if (e.target instanceof HTMLInputElement && e.target.type === "range") return;
      if (e.key === " ") { this.togglePlay(); e.preventDefault(); }
      else if (e.key === "ArrowLeft") this.setFrame(this.frame - 1, true);
      else if (e.key === "ArrowRight") this.setFrame(this.frame + 1, true);
      else if (e.key === "e") { this.showEdges = !this.showEdges; document.getElementById("edges").checked = this.showEdges; this.dirty = true; }
      else if (e.key === "r") { this.camera = framingCamera(this.aspect()); this.dirty = true; }
    });
    // Drag: orbit; shift-drag or right-drag: pan; wheel: zoom.
    let drag = null;
    this.canvas.addEventListener("contextmenu", (e) => e.preventDefault());
    this.canvas.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
      this.canvas.setPointerCapture(e.pointerId);
    });
    this.canvas.addEventListener("pointerup", () => { drag = null; });
    this.canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      const cam = this.camera;
      if (drag.pan) {
        const { right, up } = orbitAxes(cam);
        const s = (cam.distance * Math.tan(FOVY / 2) * 2) / this.canvas.clientHeight;
        for (let i = 0; i < 3; i++) cam.target[i] += s * (-dx * right[i] + dy * up[i]);
      } else {
        cam.yaw -= dx * 0.01;
        cam.pitch = Math.min(Math.max(cam.pitch + dy * 0.01, -1.55), 1.55);
      }
      this.dirty = true;
    });
    this.canvas.addEventListener("wheel", (e) => {
      this.camera.distance *= Math.exp(e.deltaY * 0.001);
      this.dirty = true;
      e.preventDefault();
    }, { passive: false });
  }

  togglePlay() {
    this.playing = !this.playing;
    this.updateControls();
  }

  /** For tests: the projection-view matrix of viewport `i` and the viewport itself. */
  view(i) {
    const vp = this.viewports()[i];
    return { viewport: vp, matrix: Array.from(viewProjection(this.camera, vp[2] / vp[3])) };
  }

  /** For tests: the (normalised) positions of sequence `s` at frame `k`. */
  positions(s, k) {
    return Array.from(this.sequences[s].positions.subarray(3 * this.v * k, 3 * this.v * (k + 1)));
  }
}

if (typeof document !== "undefined") {
  window.addEventListener("DOMContentLoaded", () => {
    const data = JSON.parse(document.getElementById("spacetime-data").textContent);
    const legend = document.getElementById("legend-bar");
    if (legend) legend.style.background = viridisGradient();
    const top = document.getElementById("legend-max");
    if (top) top.textContent = compact(data.displacement.range);
    try {
      window.spacetimeViewer = new Viewer(data);
    } catch (e) {
      document.getElementById("frame-label").textContent = `cannot show the sequence: ${e.message}`;
      throw e;
    }
  });
}
