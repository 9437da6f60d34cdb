// The viewer in a real browser (Debian's chromium, headless, software WebGL), driven by
// playwright-core: node browser.cjs DIR, DIR holding single.html (one moving sequence)
// and compare.html (a sequence beside its edit, the demo's viewer), as
// crates/viz/viewer/tests/run.sh writes them. Screenshots are decoded with pngjs and
// checked against the mesh's silhouette, rasterised here from the page's positions and
// camera matrix (pixel centres inside the projected triangles), independently of WebGL.
"use strict";
const { chromium } = require("playwright-core");
const { PNG } = require("pngjs");
const assert = require("node:assert/strict");
const path = require("node:path");

const dir = process.argv[2];
const WIDTH = 960, HEIGHT = 640;

async function open(browser, file, fragment) {
  const page = await browser.newPage({ viewport: { width: WIDTH, height: HEIGHT }, deviceScaleFactor: 1 });
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  await page.goto("file://" + path.resolve(dir, file) + fragment);
  await drawn(page);
  return { page, errors };
}

/** Waits until the viewer has drawn what it shows (no redraw pending). */
async function drawn(page) {
  await page.waitForFunction(() => window.spacetimeViewer && !window.spacetimeViewer.dirty, null, { timeout: 20000 });
  // One more animation frame, so the drawing is composited into the screenshot.
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
}

/** The canvas as {width, height, data (RGBA)} from a real screenshot. */
async function shot(page) {
  return PNG.sync.read(await page.locator("#view").screenshot());
}

/** Pixels covered by the mesh at frame `k` of sequence `s` in viewport `i`: a mask, rows from the top. */
async function silhouette(page, s, k, i, width, height) {
  const { viewport, matrix: m, faces, positions } = await page.evaluate(
    ([s, k, i]) => {
      const v = window.spacetimeViewer;
      return { ...v.view(i), faces: Array.from(v.faces), positions: v.positions(s, k) };
    },
    [s, k, i],
  );
  const [vx, vy, vw, vh] = viewport;
  const screen = [];
  for (let j = 0; j < positions.length; j += 3) {
    const p = [positions[j], positions[j + 1], positions[j + 2]];
    const c = [0, 1, 3].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
    const x = vx + ((c[0] / c[2] + 1) / 2) * vw;
    const yUp = vy + ((c[1] / c[2] + 1) / 2) * vh;
    screen.push([x, height - yUp]);
  }
  const mask = new Uint8Array(width * height);
  for (let f = 0; f < faces.length; f += 3) {
    const [a, b, c] = [screen[faces[f]], screen[faces[f + 1]], screen[faces[f + 2]]];
    const area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if (area === 0) continue;
    const x0 = Math.max(0, Math.floor(Math.min(a[0], b[0], c[0]))), x1 = Math.min(width - 1, Math.ceil(Math.max(a[0], b[0], c[0])));
    const y0 = Math.max(0, Math.floor(Math.min(a[1], b[1], c[1]))), y1 = Math.min(height - 1, Math.ceil(Math.max(a[1], b[1], c[1])));
    for (let y = y0; y <= y1; y++)
      for (let x = x0; x <= x1; x++) {
        const px = x + 0.5, py = y + 0.5;
        const e0 = ((b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])) / area;
        const e1 = ((c[0] - b[0]) * (py - b[1]) - (c[1] - b[1]) * (px - b[0])) / area;
        const e2 = ((a[0] - c[0]) * (py - c[1]) - (a[1] - c[1]) * (px - c[0])) / area;
        if (e0 >= 0 && e1 >= 0 && e2 >= 0) mask[y * width + x] = 1;
      }
  }
  return mask;
}

/** `mask` grown by `r` pixels (anti-aliasing and rasterisation rules differ at the edge). */
function dilate(mask, width, height, r) {
  const out = new Uint8Array(mask.length);
  for (let y = 0; y < height; y++)
    for (let x = 0; x < width; x++) {
      if (!mask[y * width + x]) continue;
      for (let dy = -r; dy <= r; dy++)
        for (let dx = -r; dx <= r; dx++) {
          const yy = y + dy, xx = x + dx;
          if (yy >= 0 && yy < height && xx >= 0 && xx < width) out[yy * width + xx] = 1;
        }
    }
  return out;
}

const isWhite = (img, p) => img.data[4 * p] === 255 && img.data[4 * p + 1] === 255 && img.data[4 * p + 2] === 255;
const same = (a, b, p) => [0, 1, 2].every((c) => a.data[4 * p + c] === b.data[4 * p + c]);
const saturation = (img, p) => {
  const c = [0, 1, 2].map((k) => img.data[4 * p + k]);
  return Math.max(...c) - Math.min(...c);
};
const count = (mask) => mask.reduce((s, x) => s + x, 0);
const label = (page) => page.locator("#frame-label").getAttribute("data-frame").then(Number);

async function singleSequence(browser) {
  const { page, errors } = await open(browser, "single.html", "#frame=0&paused=1");
  const k = await page.evaluate(() => window.spacetimeViewer.k);
  const first = await shot(page);
  const { width, height } = first;
  const s0 = await silhouette(page, 0, 0, 0, width, height);
  await page.evaluate((k) => { window.location.hash = `#frame=${k - 1}&paused=1`; }, k);
  await page.waitForFunction((k) => window.spacetimeViewer.frame === k - 1, k);
  await drawn(page);
  const last = await shot(page);
  const s1 = await silhouette(page, 0, k - 1, 0, width, height);

  // The mesh covers its silhouette's share of the canvas (to the boundary pixels).
  for (const [img, mask, name] of [[first, s0, "frame 0"], [last, s1, "last frame"]]) {
    let covered = 0;
    for (let p = 0; p < width * height; p++) covered += !isWhite(img, p);
    const want = count(mask);
    const share = (x) => ((100 * x) / (width * height)).toFixed(2);
    console.log(`${name}: ${share(covered)}% of the canvas drawn, silhouette ${share(want)}%`);
    assert.ok(want > 0.02 * width * height, `${name}: the mesh is drawn at a visible size`);
    assert.ok(Math.abs(covered - want) <= 0.02 * want, `${name}: ${covered} pixels drawn against ${want} in the silhouette`);
  }
  // Frame 0 and the last frame differ where the mesh moves, and nowhere else.
  const moving = dilate(s0.map((x, p) => x | s1[p]), width, height, 1);
  let differ = 0, outside = 0;
  for (let p = 0; p < width * height; p++) {
    if (same(first, last, p)) continue;
    differ++;
    if (!moving[p]) outside++;
  }
  console.log(`first and last frame: ${differ} pixels differ, ${outside} outside the two silhouettes`);
  assert.ok(differ > 0.01 * width * height, "the mesh moves between the first and the last frame");
  assert.equal(outside, 0, "pixels away from the mesh are the same in every frame");

  // The keyboard steps frames and plays.
  await page.evaluate(() => { window.location.hash = "#frame=0&paused=1"; });
  await page.waitForFunction(() => window.spacetimeViewer.frame === 0);
  await page.locator("#view").click();
  await page.keyboard.press("ArrowRight");
  await page.keyboard.press("ArrowRight");
  assert.equal(await label(page), 2, "two right arrows: frame 2");
  await page.keyboard.press("ArrowLeft");
  assert.equal(await label(page), 1, "then a left arrow: frame 1");
  await page.keyboard.press("ArrowLeft");
  await page.keyboard.press("ArrowLeft");
  assert.equal(await label(page), 0, "frame 0 is the first");
  await page.keyboard.press(" ");
  assert.equal(await page.locator("#play").textContent(), "pause", "space plays");
  await page.waitForFunction(() => window.spacetimeViewer.frame > 0, null, { timeout: 10000 });
  await page.keyboard.press(" ");
  const paused = await label(page);
  await page.waitForTimeout(400);
  assert.equal(await label(page), paused, "space pauses");
  assert.deepEqual(errors, [], "no console error");
  await page.close();
}

async function comparedSequences(browser) {
  const { page, errors } = await open(browser, "compare.html", "#frame=4&paused=1");
  const img = await shot(page);
  const { width, height } = img;
  const [left, right] = [await silhouette(page, 0, 4, 0, width, height), await silhouette(page, 1, 4, 1, width, height)];
  assert.ok(count(left) > 0 && count(right) > 0, "both meshes in view");
  // The first is grey, the second coloured by its displacement: mostly saturated.
  let colouredLeft = 0, colouredRight = 0;
  for (let p = 0; p < width * height; p++) {
    if (left[p] && saturation(img, p) > 40) colouredLeft++;
    if (right[p] && saturation(img, p) > 40) colouredRight++;
  }
  console.log(`compare: ${colouredLeft} of ${count(left)} left pixels coloured, ${colouredRight} of ${count(right)} right`);
  assert.equal(colouredLeft, 0, "the first sequence is drawn grey");
  assert.ok(colouredRight > 0.5 * count(right), "the second is coloured by its displacement");
  // The legend: a viridis bar with its top value, and the per-frame plot.
  const legend = await page.locator("#legend-bar").evaluate((e) => [getComputedStyle(e).backgroundImage, e.getBoundingClientRect().width]);
  assert.ok(legend[0].startsWith("linear-gradient") && legend[1] > 100, `legend ${legend}`);
  assert.ok(Number(await page.locator("#legend-max").textContent()) > 0, "the legend's top value");
  const bar = PNG.sync.read(await page.locator("#legend-bar").screenshot());
  const mid = (x) => 4 * (Math.floor(bar.height / 2) * bar.width + x);
  const ends = [bar.data.slice(mid(1), mid(1) + 3), bar.data.slice(mid(bar.width - 2), mid(bar.width - 2) + 3)];
  console.log(`legend ends: rgb(${Array.from(ends[0])}) to rgb(${Array.from(ends[1])})`);
  assert.ok(ends[0][2] > ends[0][1] && ends[1][0] > 200 && ends[1][2] < 100, "viridis: purple to yellow");
  await page.screenshot({ path: path.join(dir, "viewer.png") });
  // The overlay layout: one view.
  await page.selectOption("#layout", "overlay");
  await page.waitForFunction(() => window.spacetimeViewer.viewports().length === 1);
  assert.deepEqual(errors, [], "no console error");
  await page.close();
}

(async () => {
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--no-first-run"],
  });
  try {
    await singleSequence(browser);
    await comparedSequences(browser);
    console.log(`viewer: every browser check passed (screenshot: ${path.join(dir, "viewer.png")})`);
  } finally {
    await browser.close();
  }
})().catch((e) => {
  console.error(e);
  process.exit(1);
});

