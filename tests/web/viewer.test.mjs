// End-to-end test of the web viewer in headless Chromium (Debian's /usr/bin/chromium, driven by
// playwright-core from web/node_modules). run_viewer_test.sh makes a demo map, starts
// `sonomap view` and runs this with:
//   node viewer.test.mjs --url URL --map-dir DIR --web-dir web/ --screenshot OUT.png
//                        [--sim-url URL2 --sim-dir DIR2]
// Checks: the legend lists exactly the report's materials with a nonzero area; the color and
// material views render different pixels; clicking known surfaces of the synthetic office (floor,
// walls, window) shows their category and material; the RT60 panel shows the report's numbers;
// without simulation.json no simulation panel and no request for it. With --sim-url (a server of
// DIR2, which holds simulation.json and the malformed bad-*.json): the simulation overlay (markers,
// one polyline per early reflection, the parameters table, order toggles, highlighting, pair
// switching) and the panel's message for each malformed file.
// Screenshots go next to --screenshot (viewer.png, viewer-color.png, viewer-simulation.png).

import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import process from 'node:process';

function parseArgs(argv) {
  const args = {};
  for (let i = 0; i < argv.length; i += 2) {
    if (!argv[i].startsWith('--') || argv[i + 1] === undefined) throw new Error(`bad argument '${argv[i]}'`);
    args[argv[i].slice(2)] = argv[i + 1];
  }
  for (const key of ['url', 'map-dir', 'web-dir', 'screenshot'])
    if (!args[key]) throw new Error(`missing --${key}`);
  return args;
}

const args = parseArgs(process.argv.slice(2));
const require = createRequire(path.join(path.resolve(args['web-dir']), 'package.json'));
const { chromium } = require('playwright-core');
const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';

const report = JSON.parse(readFileSync(path.join(args['map-dir'], 'acoustics.json'), 'utf8'));
const assignment = JSON.parse(
  readFileSync(path.join(path.resolve(args['web-dir']), '..', 'data', 'materials', 'category_materials.json'), 'utf8'),
).categories;

let failures = 0;
const t0 = Date.now();
function log(message) {
  console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s] ${message}`);
}
function check(condition, message) {
  if (condition) {
    log(`ok   ${message}`);
  } else {
    failures += 1;
    log(`FAIL ${message}`);
  }
}

async function openViewer(url) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(m.text());
  });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.__sonomap && (window.__sonomap.ready || window.__sonomap.error), null, {
    timeout: 60000,
  });
  const error = await page.evaluate(() => window.__sonomap.error);
  if (error) throw new Error(`the viewer failed to load ${url}: ${error}`);
  return { page, errors };
}

// The simulation overlay against the simulation.json of `dir`, served at `url`.
async function simulationChecks(url, dir) {
  const sim = JSON.parse(readFileSync(path.join(dir, 'simulation.json'), 'utf8'));
  const { page, errors } = await openViewer(url);
  const state = () =>
    page.evaluate(() => {
      const s = window.__sonomap.simulation;
      return { state: s.state, error: s.error, pair: s.pair, pairs: s.pairs, highlighted: s.highlighted, paths: s.paths(), markers: s.markers() };
    });
  let st = await state();
  check(st.state === 'ready' && st.error === null, `simulation.json loaded (${st.state}${st.error ? ': ' + st.error : ''})`);
  check(
    (await page.isVisible('[data-testid=sim-section]')) && !(await page.isVisible('[data-testid=sim-error]')),
    'the simulation panel is shown, without a message',
  );
  const labels = st.markers.map((m) => m.label).sort();
  const wantLabels = [...sim.sources.map((_, i) => `S${i + 1}`), ...sim.receivers.map((_, i) => `R${i + 1}`)].sort();
  check(JSON.stringify(labels) === JSON.stringify(wantLabels), `markers for every source and receiver: ${labels.join(', ')}`);
  const p0 = sim.pairs[0];
  check(p0.early_reflections.length > 5, `the first pair has early reflections (${p0.early_reflections.length})`);
  check(st.paths.length === p0.early_reflections.length, `one polyline per early reflection: ${st.paths.length} paths, ${p0.early_reflections.length} reflections`);
  check(
    st.paths.every((p, i) => p.vertices === p0.early_reflections[i].points.length + 2 && p.order === p0.early_reflections[i].order),
    'each polyline runs source -> reflection points -> receiver',
  );
  check(st.paths.every((p) => p.visible && p.opacity > 0 && p.opacity <= 1), 'all paths visible at first, opacity in (0, 1]');
  const direct = st.paths.find((p) => p.order === 0);
  const faint = Math.min(...st.paths.map((p) => p.opacity));
  check(!direct || (direct.opacity === 1 && faint < 1), `opacity follows the gain (direct ${direct?.opacity}, faintest ${faint.toFixed(2)})`);

  // Parameters: 6 band rows with the file's values.
  const rows = await page.$$('[data-testid=sim-param-row]');
  check(rows.length === sim.bands_hz.length && rows.length === 6, `parameters table has ${rows.length} band rows`);
  let mismatches = 0;
  for (const [key, digits, scale] of [['edt_s', 2, 1], ['t20_s', 2, 1], ['t30_s', 2, 1], ['c50_db', 1, 1], ['c80_db', 1, 1], ['d50', 2, 1], ['ts_s', 0, 1000]]) {
    for (const [b, hz] of sim.bands_hz.entries()) {
      const v = p0.parameters[key][b];
      const want = v === null ? '–' : (v * scale).toFixed(digits);
      const shown = await page.textContent(`[data-testid=sim-${key}-${hz}]`);
      if (shown !== want) {
        mismatches += 1;
        log(`     ${key} at ${hz} Hz: shown ${shown}, file ${want}`);
      }
    }
  }
  check(mismatches === 0, `parameters table shows the file's EDT, T20, T30, C50, C80, D50, Ts (${mismatches} mismatches)`);
  const listed = await page.$$eval('[data-testid=sim-reflection]', (trs) => trs.map((tr) => ({ index: Number(tr.dataset.index), visible: !tr.hidden })));
  check(listed.length === p0.early_reflections.length, `the list has the ${listed.length} early reflections`);
  await page.screenshot({ path: args.screenshot.replace(/\.png$/, '-simulation.png') });

  // Toggling an order hides its paths and its rows, and brings them back.
  const order = st.paths.some((p) => p.order === 1) ? 1 : st.paths[0].order;
  const ofOrder = st.paths.filter((p) => p.order === order).length;
  await page.click(`[data-testid=sim-order-${order}]`);
  st = await state();
  const hiddenRows = await page.$$eval(`[data-testid=sim-reflection][data-order="${order}"]`, (trs) => trs.every((tr) => tr.hidden));
  check(
    st.paths.filter((p) => p.order === order).every((p) => !p.visible) && st.paths.filter((p) => p.visible).length === st.paths.length - ofOrder && hiddenRows,
    `unchecking order ${order} hides its ${ofOrder} paths and rows (${st.paths.filter((p) => p.visible).length} paths left)`,
  );
  await page.click(`[data-testid=sim-order-${order}]`);
  st = await state();
  check(st.paths.every((p) => p.visible), `checking order ${order} again shows every path`);

  // A click on a reflection in the list highlights its path (and dims the others).
  const pick = p0.early_reflections.findIndex((r) => r.order === 2);
  const target = pick >= 0 ? pick : 0;
  await page.click(`[data-testid=sim-reflection][data-index="${target}"]`);
  st = await state();
  const highlighted = await page.evaluate(() => window.__sonomap.simulation.highlightMesh());
  const others = st.paths.filter((p) => p.index !== target);
  check(
    st.highlighted === target && highlighted && others.every((p) => p.opacity <= 0.08) &&
      (await page.getAttribute(`[data-testid=sim-reflection][data-index="${target}"]`, 'aria-selected')) === 'true',
    `clicking reflection ${target} (order ${p0.early_reflections[target].order}) highlights its path`,
  );
  await page.screenshot({ path: args.screenshot.replace(/\.png$/, '-simulation-highlight.png') });
  await page.click(`[data-testid=sim-reflection][data-index="${target}"]`);
  st = await state();
  check(st.highlighted === null && !(await page.evaluate(() => window.__sonomap.simulation.highlightMesh())), 'a second click clears the highlight');

  // Another pair: its paths.
  if (sim.pairs.length > 1) {
    await page.selectOption('[data-testid=sim-pair]', '1');
    st = await state();
    check(st.pair === 1 && st.paths.length === sim.pairs[1].early_reflections.length, `pair 2: ${st.paths.length} paths for ${sim.pairs[1].early_reflections.length} reflections`);
  }
  check(errors.length === 0, `simulation: no console errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
  await page.close();

  // Malformed files: a message in the panel; the rest of the viewer works.
  for (const [file, expect] of [
    ['bad-json.json', /not valid JSON/],
    ['bad-missing.json', /receivers: missing/],
    ['bad-nan.json', /not valid JSON|finite/],
    ['bad-value.json', /pairs\[0\]\.early_reflections\[1\]\.points\[0\]: not 3 finite numbers/],
  ]) {
    const bad = await openViewer(`${url}?simulation=map/${file}`);
    const shown = await bad.page.evaluate(() => ({
      state: window.__sonomap.simulation.state,
      message: document.querySelector('[data-testid=sim-error]').textContent,
      visible: document.querySelector('[data-testid=sim-error]').offsetParent !== null,
      ready: window.__sonomap.ready,
      legend: window.__sonomap.legend.length,
    }));
    const pageErrors = bad.errors.filter((e) => !e.startsWith('Failed to load resource'));
    check(
      shown.state === 'error' && shown.visible && expect.test(shown.message) && shown.ready && shown.legend > 0 && pageErrors.length === 0,
      `${file}: message "${shown.message}", the map still works (legend ${shown.legend})`,
    );
    const at = await bad.page.evaluate(() => window.__sonomap.project([4.6, 1.6, 0.0]));
    await bad.page.mouse.click(at.x, at.y);
    await bad.page.waitForFunction(() => document.querySelector('[data-testid=pick]').dataset.picked === 'true', null, { timeout: 5000 }).catch(() => {});
    check((await bad.page.getAttribute('[data-testid=pick]', 'data-picked')) === 'true', `${file}: picking a surface still works`);
    await bad.page.close();
  }
}

const browser = await chromium.launch({
  executablePath,
  headless: true,
  // CI runs as root (no sandbox); WebGL on the CPU through SwiftShader.
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const consoleErrors = [];
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  const requests = [];
  page.on('request', (r) => requests.push(r.url()));

  await page.goto(args.url, { waitUntil: 'load' });
  await page.waitForFunction(() => window.__sonomap && (window.__sonomap.ready || window.__sonomap.error), null, {
    timeout: 60000,
  });
  const error = await page.evaluate(() => window.__sonomap.error);
  if (error) throw new Error(`the viewer failed to load the map: ${error}`);
  log(`viewer loaded ${args.url}`);
  const origin = new URL(args.url).origin;
  check(
    requests.every((u) => u.startsWith(origin) || u.startsWith('data:')),
    `every request goes to the local server (${requests.length} requests)`,
  );

  // Legend: exactly the report's materials with a nonzero area, with their areas.
  const expected = report.materials.filter((m) => m.area_m2 > 0);
  const legend = await page.$$eval('[data-testid=legend-item]', (items) =>
    items.map((li) => ({
      material: li.dataset.material,
      area: li.querySelector('[data-testid=legend-area]').textContent,
      visible: li.offsetParent !== null,
    })),
  );
  check(
    JSON.stringify(legend.map((l) => l.material).sort()) === JSON.stringify(expected.map((m) => m.name).sort()),
    `legend lists the report's ${expected.length} materials: ${legend.map((l) => l.material).join(', ')}`,
  );
  check(expected.length >= 5, `the demo map has several materials (${expected.length})`);
  for (const m of expected) {
    const item = legend.find((l) => l.material === m.name);
    check(item && item.visible && item.area === `${m.area_m2.toFixed(1)} m²`, `legend area of ${m.name}: ${item?.area}`);
  }

  // RT60 panel: the report's numbers per band.
  for (const [i, band] of report.bands_hz.entries()) {
    for (const [key, values] of [
      ['rt60-sabine', report.rt60_sabine_s],
      ['rt60-eyring', report.rt60_eyring_s],
    ]) {
      const text = await page.textContent(`[data-testid=${key}-${band}]`);
      const want = values[i] === null ? '–' : values[i].toFixed(2);
      if (text !== want) check(false, `${key} at ${band} Hz: shown ${text}, report ${want}`);
    }
  }
  check(true, `RT60 panel checked against the report in ${report.bands_hz.length} bands`);

  // Views: color and material render differently.
  const canvas = page.locator('[data-testid=canvas]');
  const stats = () => page.evaluate(() => window.__sonomap.pixelStats());
  const material = await stats();
  check(material.foreground > 0.15, `the map covers ${(100 * material.foreground).toFixed(0)} % of the canvas`);
  await page.click('[data-testid=view-color]');
  check((await page.evaluate(() => window.__sonomap.mode)) === 'color', 'color button switches to the color view');
  const color = await stats();
  await canvas.screenshot({ path: args.screenshot.replace(/\.png$/, '-color.png') });
  const meanDelta = material.mean.reduce((s, v, k) => s + Math.abs(v - color.mean[k]), 0);
  const keys = new Set([...Object.keys(material.histogram), ...Object.keys(color.histogram)]);
  let histDelta = 0;
  for (const k of keys) histDelta += Math.abs((material.histogram[k] ?? 0) - (color.histogram[k] ?? 0));
  histDelta /= material.width * material.height;
  check(histDelta > 0.2, `toggling views changes the pixels (histogram distance ${histDelta.toFixed(2)}, mean RGB change ${meanDelta.toFixed(1)})`);
  await page.click('[data-testid=view-material]');
  const back = await stats();
  const backDelta = back.mean.reduce((s, v, k) => s + Math.abs(v - material.mean[k]), 0);
  check(backDelta < 0.5, `material button restores the material view (mean RGB change ${backDelta.toFixed(2)})`);

  // Clicks on known surfaces of the synthetic office (6.7 x 6.8 x 2.5 m, map frame, metres):
  // the camera is placed so the point is in plain view, then the mouse clicks its projection.
  const targets = [
    // The floor right below the robot's path is never seen at 60 frames: a point 1.7 m off centre.
    { name: 'floor', category: 'floor', point: [4.6, 1.6, 0.0], camera: [4.0, 3.0, 2.2] },
    { name: 'south wall', category: 'wall', point: [4.4, 0.0, 1.7], camera: [4.0, 3.6, 1.4] },
    { name: 'east wall', category: 'wall', point: [6.7, 4.6, 1.6], camera: [3.0, 4.4, 1.4] },
    { name: 'window', category: 'window', point: [3.2, 6.8, 1.5], camera: [3.2, 3.0, 1.3] },
  ];
  for (const t of targets) {
    await page.evaluate(({ camera, point }) => window.__sonomap.setCamera({ position: camera, target: point }), t);
    const at = await page.evaluate((p) => window.__sonomap.project(p), t.point);
    const count = await page.getAttribute('[data-testid=pick]', 'data-count');
    await page.mouse.click(at.x, at.y);
    await page.waitForFunction((c) => document.querySelector('[data-testid=pick]').dataset.count !== c, count);
    const shown = await page.evaluate(() => ({
      category: document.querySelector('[data-testid=pick-category]').dataset.value,
      material: document.querySelector('[data-testid=pick-material]').textContent,
      confidence: document.querySelector('[data-testid=pick-confidence]').textContent,
      alpha500: document.querySelector('[data-testid=pick-alpha-500]')?.textContent,
      point: window.__sonomap.lastPick?.point,
    }));
    const want = assignment[t.category];
    const reportMaterial = report.materials.find((m) => m.name === want);
    const alphaWant = reportMaterial?.absorption[report.bands_hz.indexOf(500)]?.toFixed(2);
    check(
      shown.category === t.category && shown.material === want,
      `click on the ${t.name} at (${t.point.join(', ')}) shows ${shown.category} / ${shown.material} (want ${t.category} / ${want}), ` +
        `confidence ${shown.confidence}, hit (${shown.point?.map((x) => x.toFixed(2)).join(', ')})`,
    );
    check(/^\d+ %$/.test(shown.confidence), `confidence shown as a percentage (${shown.confidence})`);
    check(shown.alpha500 === alphaWant, `absorption at 500 Hz of ${want}: ${shown.alpha500} (report ${alphaWant})`);
  }

  // The screenshot: the default view of the material map with a floor point picked.
  await page.evaluate(() => window.__sonomap.resetCamera());
  const floor = await page.evaluate(() => window.__sonomap.project([4.6, 1.6, 0.0]));
  await page.mouse.click(floor.x, floor.y);
  await page.waitForTimeout(100);
  await page.screenshot({ path: args.screenshot });
  log(`screenshot ${args.screenshot}`);

  // No simulation.json in this folder: no panel, and the viewer did not ask for one.
  const noSim = await page.evaluate(() => ({
    state: window.__sonomap.simulation.state,
    hidden: document.querySelector('[data-testid=sim-section]').hidden,
  }));
  check(noSim.state === 'none' && noSim.hidden, `no simulation.json: no simulation panel (${JSON.stringify(noSim)})`);
  check(!requests.some((u) => u.includes('simulation.json')), 'no simulation.json: not requested (map-files.json lists the folder)');

  check(consoleErrors.length === 0, `no console errors${consoleErrors.length ? ': ' + consoleErrors.join(' | ') : ''}`);

  if (args['sim-url']) await simulationChecks(args['sim-url'], args['sim-dir']);
} finally {
  await browser.close();
}

log(failures ? `${failures} check(s) failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
