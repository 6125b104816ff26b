// sonomap viewer: a map's glTF surface mesh (`sonomap acoustics --mesh map.glb`) and its acoustic
// report (acoustics.json), shown with three.js. Material view colors each surface by its category's
// display color; color view shows the voxel colors. Clicking a surface shows its category, material,
// confidence and absorption per octave band; the side panel lists the materials present with their
// areas and the RT60 per band. With a simulation.json (`sonomap simulate -o`), the simulation overlay
// (simulation.js): sources, receivers, early reflection paths and the pair's room parameters.
//
// URL parameters: ?map=DIR/ (default "map/", as `sonomap view` serves it), ?mesh=URL, ?report=URL,
// ?simulation=URL, ?view=color|material. `window.__sonomap` exposes the state and camera helpers
// for tests.

import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { createSimulationOverlay } from './simulation.js';
import './style.css';

// include/sonomap/core/category.hpp: ids, names and display colors (sRGB).
const CATEGORIES = ['wall', 'floor', 'ceiling', 'window', 'door', 'furniture', 'electronics', 'chair'];
const CATEGORY_COLORS = [
  [174, 174, 174],
  [222, 158, 102],
  [120, 180, 230],
  [80, 220, 220],
  [160, 82, 45],
  [230, 190, 50],
  [200, 60, 200],
  [60, 170, 60],
];
const UNKNOWN_COLOR = [70, 70, 78]; // the core's unknown color is black; a dark grey reads better

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(window.location.search);
const mapBase = params.get('map') ?? 'map/';
let meshUrl = params.get('mesh') ?? `${mapBase}map.glb`;
const reportUrl = params.get('report') ?? `${mapBase}acoustics.json`;
const simulationParam = params.get('simulation');

const api = {
  ready: false,
  error: null,
  mode: 'material',
  meshUrl,
  reportUrl,
  report: null,
  legend: [],
  lastPick: null,
  frames: 0,
  simulation: { state: 'none', error: null },
};
window.__sonomap = api;

function categoryId(name) {
  const i = CATEGORIES.indexOf(name);
  return i >= 0 ? i : 255;
}
function categoryCss(id) {
  const c = id < CATEGORIES.length ? CATEGORY_COLORS[id] : UNKNOWN_COLOR;
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}
function srgbToLinear(c) {
  return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4);
}
function fmt(x, digits = 2) {
  return x === null || x === undefined || Number.isNaN(x) ? '–' : Number(x).toFixed(digits);
}
function bandLabel(hz) {
  return hz >= 1000 ? `${hz / 1000}k` : `${hz}`;
}
function setStatus(text, state) {
  $('status').textContent = text;
  $('status').hidden = !text;
  $('app').dataset.state = state;
}

// ---------------------------------------------------------------- renderer, scene, camera

const canvas = $('canvas');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
renderer.setClearColor(0xf3f4f6, 1);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(45, 1, 0.02, 200);
const controls = new OrbitControls(camera, canvas);
controls.enableDamping = false;
controls.screenSpacePanning = true;

scene.add(new THREE.HemisphereLight(0xffffff, 0xb8b8c0, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.1);
sun.position.set(0.4, 1.0, 0.7);
scene.add(sun);

let renderQueued = false;
function render() {
  renderQueued = false;
  renderer.render(scene, camera);
  api.frames += 1;
}
function requestRender() {
  if (!renderQueued) {
    renderQueued = true;
    requestAnimationFrame(render);
  }
}
controls.addEventListener('change', requestRender);

function resize() {
  const viewport = $('viewport');
  const w = Math.max(1, viewport.clientWidth);
  const h = Math.max(1, viewport.clientHeight);
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  render();
}
new ResizeObserver(resize).observe($('viewport'));

// ---------------------------------------------------------------- the map

let root = null; // the glTF root node: map frame (Z-up) -> world (Y-up)
const surfaces = []; // {mesh, category, info, materials: {material, color}}
const marker = new THREE.Mesh(
  new THREE.SphereGeometry(1, 20, 14),
  new THREE.MeshBasicMaterial({ color: 0xe11d48, depthTest: false, transparent: true, opacity: 0.9 }),
);
marker.renderOrder = 10;
marker.visible = false;
scene.add(marker);

function mapToWorld(p) {
  return new THREE.Vector3(p[0], p[1], p[2]).applyMatrix4(root.matrixWorld);
}
function worldToMap(v) {
  const inv = root.matrixWorld.clone().invert();
  const p = v.clone().applyMatrix4(inv);
  return [p.x, p.y, p.z];
}

function prepareSurfaces(gltf) {
  root = gltf.scene.children[0];
  scene.add(gltf.scene);
  gltf.scene.updateMatrixWorld(true);
  gltf.scene.traverse((object) => {
    if (!object.isMesh) return;
    const extras = object.material.userData ?? {};
    const category = categoryId(extras.category);
    const geometry = object.geometry;
    // sonomap writes 8-bit sRGB colors / 255; three treats vertex colors as linear.
    const colors = geometry.getAttribute('color');
    if (colors) {
      for (let i = 0; i < colors.count; i += 1) {
        colors.setXYZ(i, srgbToLinear(colors.getX(i)), srgbToLinear(colors.getY(i)), srgbToLinear(colors.getZ(i)));
      }
      colors.needsUpdate = true;
    }
    const c = category < CATEGORIES.length ? CATEGORY_COLORS[category] : UNKNOWN_COLOR;
    const materialView = new THREE.MeshLambertMaterial({
      color: new THREE.Color().setRGB(c[0] / 255, c[1] / 255, c[2] / 255, THREE.SRGBColorSpace),
    });
    const colorView = new THREE.MeshLambertMaterial({ vertexColors: Boolean(colors), color: 0xffffff });
    object.material.dispose();
    object.material = materialView;
    surfaces.push({ mesh: object, category, info: extras, materials: { material: materialView, color: colorView } });
  });
}

function setView(mode) {
  if (mode !== 'color' && mode !== 'material') throw new Error(`unknown view '${mode}'`);
  api.mode = mode;
  for (const s of surfaces) s.mesh.material = s.materials[mode];
  for (const id of ['view-material', 'view-color']) {
    const button = $(id);
    const active = button.dataset.mode === mode;
    button.classList.toggle('active', active);
    button.setAttribute('aria-pressed', String(active));
  }
  $('app').dataset.view = mode;
  render();
}

function setCeilingVisible(visible) {
  for (const s of surfaces) if (s.category === 2) s.mesh.visible = visible;
  $('show-ceiling').checked = visible;
  render();
}

// Bounds (map frame) of the visible surfaces, for camera framing.
function mapBounds(includeCeiling = true) {
  const box = new THREE.Box3();
  for (const s of surfaces) {
    if (!includeCeiling && s.category === 2) continue;
    s.mesh.geometry.computeBoundingBox();
    box.union(s.mesh.geometry.boundingBox);
  }
  return box; // the meshes' local frame is the map frame (the root node rotates)
}

// Camera from map-frame points.
function setCamera({ position, target }) {
  camera.position.copy(mapToWorld(position));
  controls.target.copy(mapToWorld(target));
  camera.up.set(0, 1, 0);
  controls.update();
  render();
}

function resetCamera() {
  const box = mapBounds(false);
  const center = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3());
  const radius = 0.5 * size.length();
  const distance = (radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2))) * 0.92;
  const azimuth = THREE.MathUtils.degToRad(-115); // from the south-west corner
  const elevation = THREE.MathUtils.degToRad(52);
  const target = [center.x, center.y, box.min.z + 0.25 * size.z];
  const position = [
    target[0] + distance * Math.cos(elevation) * Math.cos(azimuth),
    target[1] + distance * Math.cos(elevation) * Math.sin(azimuth),
    target[2] + distance * Math.sin(elevation),
  ];
  setCamera({ position, target });
}

// Client (CSS pixel) coordinates of a map-frame point.
function project(p) {
  const v = mapToWorld(p).project(camera);
  const rect = canvas.getBoundingClientRect();
  return {
    x: rect.left + ((v.x + 1) / 2) * rect.width,
    y: rect.top + ((1 - v.y) / 2) * rect.height,
    visible: v.z > -1 && v.z < 1,
  };
}

// ---------------------------------------------------------------- picking

const raycaster = new THREE.Raycaster();
function pick(clientX, clientY) {
  const rect = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const meshes = surfaces.filter((s) => s.mesh.visible).map((s) => s.mesh);
  const hit = raycaster.intersectObjects(meshes, false)[0];
  if (!hit) return null;
  const surface = surfaces.find((s) => s.mesh === hit.object);
  const confidenceAttr = hit.object.geometry.getAttribute('_confidence');
  const confidence = confidenceAttr ? confidenceAttr.getX(hit.face.a) : null;
  const info = surface.info;
  let absorption = info.absorption ?? null;
  if (!absorption && api.report) {
    const m = api.report.materials.find((r) => r.name === info.material);
    if (m) absorption = { bands_hz: api.report.bands_hz, coefficients: m.absorption };
  }
  return {
    category: surface.category < CATEGORIES.length ? CATEGORIES[surface.category] : 'unknown',
    categoryId: surface.category,
    material: info.material ?? 'unknown',
    confidence,
    absorption,
    point: worldToMap(hit.point),
    worldPoint: hit.point.clone(),
  };
}

function showPick(result) {
  api.lastPick = result ? { ...result, worldPoint: undefined } : null;
  $('pick').dataset.picked = String(Boolean(result));
  $('pick').dataset.count = String(Number($('pick').dataset.count ?? 0) + 1);
  $('pick-empty').hidden = Boolean(result);
  $('pick-details').hidden = !result;
  $('pick-absorption').hidden = !result;
  if (!result) {
    marker.visible = false;
    $('pick-empty').textContent = 'Nothing there: click a surface.';
    render();
    return;
  }
  const swatch = `<span class="swatch" style="background:${categoryCss(result.categoryId)}"></span>`;
  $('pick-category').innerHTML = `${swatch}${result.category}`;
  $('pick-category').dataset.value = result.category;
  $('pick-material').textContent = result.material;
  $('pick-confidence').textContent =
    result.confidence === null ? '–' : `${Math.round(result.confidence * 100)} %`;
  $('pick-confidence').dataset.value = result.confidence === null ? '' : String(result.confidence);
  $('pick-position').textContent = result.point.map((x) => x.toFixed(2)).join(', ') + ' m';
  const table = $('pick-absorption');
  if (result.absorption) {
    // Only the bands with data (the database may have 63 Hz / 8 kHz gaps).
    const keep = result.absorption.coefficients.map((a) => a !== null && a !== undefined);
    const bands = result.absorption.bands_hz.filter((_, i) => keep[i]);
    const coefs = result.absorption.coefficients.filter((_, i) => keep[i]);
    table.innerHTML =
      `<caption>absorption coefficient per octave band</caption>` +
      `<tr><th>Hz</th>${bands.map((b) => `<th>${bandLabel(b)}</th>`).join('')}</tr>` +
      `<tr><th>α</th>${coefs.map((a, i) => `<td data-testid="pick-alpha-${bands[i]}">${fmt(a)}</td>`).join('')}</tr>`;
  } else {
    table.innerHTML = '<caption>no absorption data for this material</caption>';
  }
  const size = mapBounds().getSize(new THREE.Vector3()).length();
  marker.scale.setScalar(Math.max(0.03, 0.006 * size));
  marker.position.copy(result.worldPoint);
  marker.visible = true;
  render();
}

let downAt = null;
canvas.addEventListener('pointerdown', (e) => {
  downAt = { x: e.clientX, y: e.clientY };
});
canvas.addEventListener('pointerup', (e) => {
  if (!api.ready || !downAt || e.button !== 0) return;
  const moved = Math.hypot(e.clientX - downAt.x, e.clientY - downAt.y);
  downAt = null;
  if (moved > 4) return; // an orbit drag, not a click
  showPick(pick(e.clientX, e.clientY));
});

// ---------------------------------------------------------------- panels

function buildLegend(report) {
  const legend = $('legend');
  legend.innerHTML = '';
  const total = report.surface_area_m2 || 1;
  api.legend = [];
  for (const m of report.materials) {
    if (!(m.area_m2 > 0)) continue;
    const ids = m.categories.map(categoryId);
    const li = document.createElement('li');
    li.dataset.testid = 'legend-item';
    li.setAttribute('data-testid', 'legend-item');
    li.dataset.material = m.name;
    li.dataset.categories = m.categories.join(',');
    li.dataset.area = String(m.area_m2);
    li.innerHTML =
      `<span class="swatches">${ids.map((id) => `<span class="swatch" style="background:${categoryCss(id)}"></span>`).join('')}</span>` +
      `<span class="name"><span class="material">${m.name}</span><span class="categories">${m.categories.join(', ')}</span></span>` +
      `<span class="area" data-testid="legend-area">${fmt(m.area_m2, 1)} m²</span>`;
    li.title = `${((100 * m.area_m2) / total).toFixed(1)} % of the surface; click to hide / show`;
    li.addEventListener('click', () => {
      const hidden = li.classList.toggle('hidden');
      for (const s of surfaces) {
        if (ids.includes(s.category) && !(s.category === 2 && !$('show-ceiling').checked)) s.mesh.visible = !hidden;
      }
      render();
    });
    legend.appendChild(li);
    api.legend.push({ material: m.name, categories: m.categories, area_m2: m.area_m2 });
  }
  if (report.unknown_area_m2 > 0) {
    const li = document.createElement('li');
    li.className = 'unknown';
    li.setAttribute('data-testid', 'legend-unknown');
    const treated = report.unknown_treatment ? `treated as ${report.unknown_treatment}` : '';
    li.innerHTML =
      `<span class="swatches"><span class="swatch" style="background:${categoryCss(255)}"></span></span>` +
      `<span class="name"><span class="material">no category</span><span class="categories">${treated}</span></span>` +
      `<span class="area">${fmt(report.unknown_area_m2, 1)} m²</span>`;
    legend.appendChild(li);
  }
}

function buildRt60(report) {
  const bands = report.bands_hz;
  const row = (label, key, values, digits) =>
    `<tr><th>${label}</th>${values.map((v, i) => `<td data-testid="${key}-${bands[i]}">${fmt(v, digits)}</td>`).join('')}</tr>`;
  $('rt60').innerHTML =
    `<tr><th>Hz</th>${bands.map((b) => `<th>${bandLabel(b)}</th>`).join('')}</tr>` +
    row('Sabine s', 'rt60-sabine', report.rt60_sabine_s, 2) +
    row('Eyring s', 'rt60-eyring', report.rt60_eyring_s, 2) +
    row('mean α', 'mean-absorption', report.mean_absorption, 2);
  $('room-summary').textContent =
    `volume ${fmt(report.volume_m3, 1)} m³ (${report.volume_method === 'enclosed' ? 'enclosed' : 'observed free space'}), ` +
    `surface ${fmt(report.surface_area_m2, 1)} m², ${report.resolution_m * 100} cm voxels`;
}

// Mean color and a coarse color histogram of the rendered canvas, for tests.
function pixelStats() {
  render();
  const w = 160;
  const h = Math.max(1, Math.round((canvas.height / canvas.width) * w));
  const c2 = document.createElement('canvas');
  c2.width = w;
  c2.height = h;
  const ctx = c2.getContext('2d', { willReadFrequently: true });
  ctx.drawImage(canvas, 0, 0, w, h);
  const data = ctx.getImageData(0, 0, w, h).data;
  const mean = [0, 0, 0];
  const bins = new Map();
  for (let i = 0; i < data.length; i += 4) {
    for (let k = 0; k < 3; k += 1) mean[k] += data[i + k];
    const key = ((data[i] >> 5) << 6) | ((data[i + 1] >> 5) << 3) | (data[i + 2] >> 5);
    bins.set(key, (bins.get(key) ?? 0) + 1);
  }
  const n = data.length / 4;
  const background = [243, 244, 246];
  let foreground = 0;
  for (let i = 0; i < data.length; i += 4) {
    if (Math.abs(data[i] - background[0]) + Math.abs(data[i + 1] - background[1]) + Math.abs(data[i + 2] - background[2]) > 12) foreground += 1;
  }
  return { width: w, height: h, mean: mean.map((m) => m / n), histogram: Object.fromEntries(bins), foreground: foreground / n };
}

// ---------------------------------------------------------------- load

async function fetchJson(url) {
  const response = await fetch(url, { cache: 'no-cache' });
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status} ${response.statusText}`);
  try {
    return await response.json();
  } catch (e) {
    throw new Error(`${url}: not valid JSON (${e.message})`);
  }
}

// `sonomap view` answers map-files.json with the viewer's files the map folder has, so that no
// missing optional file is requested (a 404 is a console error). null: not known (another static
// server, or ?map= names another folder).
async function mapFiles() {
  if (params.get('map')) return null;
  const response = await fetch('map-files.json', { cache: 'no-cache' }).catch(() => null);
  if (!response || !response.ok) return null;
  const listing = await response.json().catch(() => null);
  return Array.isArray(listing?.files) ? listing.files : null;
}

// map.glb, else map.gltf (`sonomap map --mesh gltf`), unless ?mesh= names the file.
async function chooseMesh(files) {
  if (params.get('mesh')) return;
  if (files) {
    if (!files.includes('map.glb') && files.includes('map.gltf')) meshUrl = api.meshUrl = `${mapBase}map.gltf`;
    return;
  }
  const glb = await fetch(meshUrl, { method: 'HEAD', cache: 'no-cache' }).catch(() => null);
  if (glb && glb.ok) return;
  const gltf = `${mapBase}map.gltf`;
  const alt = await fetch(gltf, { method: 'HEAD', cache: 'no-cache' }).catch(() => null);
  if (alt && alt.ok) meshUrl = api.meshUrl = gltf;
}

// simulation.json of the map folder (or ?simulation=URL), when there is one: the overlay. Its
// errors stay in its panel.
async function loadSimulation(files) {
  let url = simulationParam;
  if (!url) {
    if (files && !files.includes('simulation.json')) return;
    url = `${mapBase}simulation.json`;
  }
  const overlay = createSimulationOverlay({ root, size: mapBounds().getSize(new THREE.Vector3()).length(), render: requestRender });
  api.simulation = overlay.api;
  overlay.setLoading(url);
  let data;
  try {
    const response = await fetch(url, { cache: 'no-cache' });
    // Not listed (another server): a missing file just means no simulation.
    if (response.status === 404 && !simulationParam && !files) {
      api.simulation = { state: 'none', error: null };
      return;
    }
    if (!response.ok) throw new Error(`HTTP ${response.status} ${response.statusText}`);
    const text = await response.text();
    try {
      data = JSON.parse(text);
    } catch (e) {
      throw new Error(`not valid JSON (${e.message})`);
    }
  } catch (e) {
    overlay.setError(`${url}: ${e.message ?? e}`);
    console.warn(`sonomap: simulation ${url}: ${e.message ?? e}`);
    return;
  }
  overlay.show(data, url);
  if (api.simulation.error) console.warn(`sonomap: ${api.simulation.error}`);
}

async function main() {
  setStatus('Loading map…', 'loading');
  const files = await mapFiles();
  await chooseMesh(files);
  const [report, gltf] = await Promise.all([
    fetchJson(reportUrl),
    new GLTFLoader().loadAsync(meshUrl).catch((e) => {
      throw new Error(`${meshUrl}: ${e.message ?? e}`);
    }),
  ]);
  api.report = report;
  prepareSurfaces(gltf);
  if (surfaces.length === 0) throw new Error(`${meshUrl}: no surfaces in the mesh`);
  buildLegend(report);
  buildRt60(report);
  const box = mapBounds();
  const size = box.getSize(new THREE.Vector3());
  $('map-summary').textContent = `${size.x.toFixed(1)} × ${size.y.toFixed(1)} × ${size.z.toFixed(1)} m · ${decodeURI(meshUrl)}`;
  setCeilingVisible(false);
  setView(params.get('view') === 'color' ? 'color' : 'material');
  resize();
  resetCamera();
  setStatus('', 'ready');
  await loadSimulation(files).catch((e) => {
    api.simulation = { state: 'error', error: String(e.message ?? e) };
    console.warn(e);
  });
  api.ready = true;
}

$('view-material').addEventListener('click', () => setView('material'));
$('view-color').addEventListener('click', () => setView('color'));
$('show-ceiling').addEventListener('change', (e) => setCeilingVisible(e.target.checked));
$('reset-camera').addEventListener('click', () => resetCamera());

Object.assign(api, {
  setView,
  setCamera,
  resetCamera,
  setCeilingVisible,
  project,
  pick,
  pixelStats,
  render,
  bounds: () => {
    const b = mapBounds();
    return { min: b.min.toArray(), max: b.max.toArray() };
  },
});

main().catch((e) => {
  api.error = String(e.message ?? e);
  console.error(e);
  setStatus(`Could not load the map: ${api.error}`, 'error');
});
