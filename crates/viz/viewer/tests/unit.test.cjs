// The viewer's pure functions against values worked out by hand or by another route
// (node --test; run by the viewer layer of `cargo xtask verify`).
"use strict";
const test = require("node:test");
const assert = require("node:assert/strict");
const v = require("../viewer.js");

const close = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} against ${b}`);

/** Column-major matrix times [x, y, z, 1], divided by w. */
function apply(m, p) {
  const out = [0, 1, 2, 3].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
  return out.slice(0, 3).map((c) => c / out[3]);
}

test("base64 decodes as node's Buffer does", () => {
  const values = new Float32Array([0, -1.5, 3.25e-30, 1e30, Math.PI]);
  const text = Buffer.from(values.buffer).toString("base64");
  assert.deepEqual(Array.from(v.decodeFloat32(text)), Array.from(values));
  const ints = new Uint32Array([0, 1, 4294967295, 123456789]);
  assert.deepEqual(Array.from(v.decodeUint32(Buffer.from(ints.buffer).toString("base64"))), Array.from(ints));
});

test("lookAt puts the eye at the origin and the target on the -z axis", () => {
  const eye = [3, 2, -1], target = [0.5, -1, 2];
  const m = v.lookAt(eye, target, [0, 1, 0]);
  apply(m, eye).forEach((c, i) => close(c, 0, 1e-6, `eye ${i}`));
  const t = apply(m, target);
  const d = Math.hypot(3 - 0.5, 2 + 1, -1 - 2);
  close(t[0], 0, 1e-6, "x");
  close(t[1], 0, 1e-6, "y");
  close(t[2], -d, 1e-5, "z");
});

test("perspective maps the near and far planes to -1 and +1 and the view's edge to 1", () => {
  const fovy = 0.7, aspect = 1.6, near = 0.5, far = 9;
  const m = v.perspective(fovy, aspect, near, far);
  close(apply(m, [0, 0, -near])[2], -1, 1e-6, "near");
  close(apply(m, [0, 0, -far])[2], 1, 1e-5, "far");
  const z = -3, top = 3 * Math.tan(fovy / 2);
  close(apply(m, [0, top, z])[1], 1, 1e-6, "top edge");
  close(apply(m, [top * aspect, 0, z])[0], 1, 1e-6, "right edge");
});

test("multiply is the matrix product (against a hand-worked 2x2 block)", () => {
  const a = new Float32Array(16), b = new Float32Array(16);
  // a = [[1, 2], [3, 4]] and b = [[5, 6], [7, 8]] in the top-left corner, column-major.
  a.set([1, 3], 0); a.set([2, 4], 4);
  b.set([5, 7], 0); b.set([6, 8], 4);
  const c = v.multiply(a, b);
  assert.deepEqual([c[0], c[4], c[1], c[5]], [19, 22, 43, 50]);
});

test("the framing camera sees the whole unit sphere at every aspect", () => {
  for (const aspect of [0.3, 1, 2.5]) {
    const cam = v.framingCamera(aspect);
    const m = v.viewProjection(cam, aspect);
    for (let i = 0; i < 2000; i++) {
      // Points on the unit sphere (a Fibonacci lattice).
      const y = 1 - (2 * (i + 0.5)) / 2000, r = Math.sqrt(1 - y * y), phi = i * 2.399963;
      const p = apply(m, [r * Math.cos(phi), y, r * Math.sin(phi)]);
      assert.ok(Math.abs(p[0]) < 1 && Math.abs(p[1]) < 1 && Math.abs(p[2]) < 1, `aspect ${aspect}: ${p}`);
    }
  }
});

test("orbitEye keeps the distance and the pitch", () => {
  const cam = { target: [1, 2, 3], distance: 5, yaw: 1.1, pitch: 0.4 };
  const e = v.orbitEye(cam);
  close(Math.hypot(e[0] - 1, e[1] - 2, e[2] - 3), 5, 1e-12, "distance");
  close(Math.asin((e[1] - 2) / 5), 0.4, 1e-12, "pitch");
});

test("vertex normals of a regular tetrahedron point away from its centre", () => {
  const p = new Float32Array([1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1]);
  // Outward-oriented faces.
  const faces = new Uint32Array([0, 1, 2, 0, 3, 1, 0, 2, 3, 1, 3, 2]);
  const n = v.vertexNormals(p, 0, faces, 4, new Float32Array(12));
  for (let i = 0; i < 4; i++) {
    const r = Math.sqrt(3);
    for (let c = 0; c < 3; c++) close(n[3 * i + c], p[3 * i + c] / r, 1e-6, `vertex ${i}`);
  }
});

test("viridis meets matplotlib's values at its ends and middle", () => {
  // matplotlib.cm.viridis(0), (0.5), (1) in sRGB.
  const want = [[0.267004, 0.004874, 0.329415], [0.127568, 0.566949, 0.550556], [0.993248, 0.906157, 0.143936]];
  [0, 0.5, 1].forEach((t, i) => v.viridis(t).forEach((c, k) => close(c, want[i][k], 0.01, `t=${t}`)));
  assert.deepEqual(v.viridis(-3), v.viridis(0));
  assert.deepEqual(v.viridis(7), v.viridis(1));
});

test("frameAt is the last frame at or before t", () => {
  const times = [0, 0.5, 0.75, 2, 10];
  const cases = [[-1, 0], [0, 0], [0.49, 0], [0.5, 1], [0.8, 2], [1.99, 2], [2, 3], [9.9, 3], [10, 4], [99, 4]];
  for (const [t, k] of cases) assert.equal(v.frameAt(times, t), k, `t = ${t}`);
  assert.equal(v.frameAt([3], 100), 0);
});

test("the fragment gives the frame and the pause", () => {
  assert.deepEqual(v.parseFragment("#frame=12&paused=1"), { frame: 12, paused: true });
  assert.deepEqual(v.parseFragment("#paused=0&frame=3"), { frame: 3, paused: false });
  assert.deepEqual(v.parseFragment(""), { frame: null, paused: false });
  assert.deepEqual(v.parseFragment("#frame=-2"), { frame: null, paused: false });
  assert.deepEqual(v.parseFragment("#frame=1e3"), { frame: null, paused: false });
});

test("an icosahedron has 30 edges, each once", () => {
  const faces = [0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
    3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1];
  const e = v.uniqueEdges(new Uint32Array(faces));
  assert.equal(e.length, 60);
  const keys = new Set();
  for (let i = 0; i < e.length; i += 2) {
    assert.ok(e[i] < e[i + 1]);
    keys.add(`${e[i]}-${e[i + 1]}`);
  }
  assert.equal(keys.size, 30);
});

test("compact writes four significant digits", () => {
  assert.equal(v.compact(1.4142135623730951), "1.414");
  assert.equal(v.compact(12), "12");
  assert.equal(v.compact(0.000123456), "0.0001235");
  assert.equal(v.compact(2.5e-12), "2.5e-12");
});
