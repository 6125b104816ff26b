// The simulation overlay: `sonomap simulate ... -o DIR` writes DIR/simulation.json (docs/simulation.md,
// "Outputs"). Shown over the map: the sources and receivers as labelled spheres, the early
// reflection paths of the selected pair as polylines (source -> reflection points -> receiver)
// colored by order, opacity from the path's mean gain; in the panel the pair, the orders shown,
// the pair's ISO 3382 parameters per band and the list of early reflections (a click highlights
// a path). A malformed file gives a message in the panel and leaves the rest of the viewer alone.

import * as THREE from 'three';

// simulation.json `parameters`: key, column label, unit scale, digits.
export const PARAMETERS = [
  { key: 'edt_s', label: 'EDT s', scale: 1, digits: 2 },
  { key: 't20_s', label: 'T20 s', scale: 1, digits: 2 },
  { key: 't30_s', label: 'T30 s', scale: 1, digits: 2 },
  { key: 'c50_db', label: 'C50 dB', scale: 1, digits: 1 },
  { key: 'c80_db', label: 'C80 dB', scale: 1, digits: 1 },
  { key: 'd50', label: 'D50', scale: 1, digits: 2 },
  { key: 'ts_s', label: 'Ts ms', scale: 1000, digits: 0 },
];

// Path colors by reflection order (sRGB): direct, 1st, 2nd, 3rd, 4th, 5th; higher orders grey.
const ORDER_COLORS = ['#111827', '#dc2626', '#2563eb', '#7c3aed', '#ea580c', '#0d9488'];
const HIGH_ORDER_COLOR = '#6b7280';
const SOURCE_COLOR = '#be123c';
const RECEIVER_COLOR = '#1d4ed8';
// Opacity from the path's mean gain relative to the pair's loudest path: 0 dB -> 1, -GAIN_RANGE_DB
// and below -> MIN_OPACITY.
const GAIN_RANGE_DB = 30;
const MIN_OPACITY = 0.15;
const DIMMED_OPACITY = 0.08; // the other paths while one is highlighted

export function orderColor(order) {
  return order < ORDER_COLORS.length ? ORDER_COLORS[order] : HIGH_ORDER_COLOR;
}
export function orderName(order) {
  if (order === 0) return 'direct';
  const suffix = order % 10 === 1 && order !== 11 ? 'st' : order % 10 === 2 && order !== 12 ? 'nd' : order % 10 === 3 && order !== 13 ? 'rd' : 'th';
  return `${order}${suffix}`;
}

// Energy mean over the bands with a value, in dB; null when there is none.
export function meanGainDb(gains) {
  const values = gains.filter((g) => g !== null);
  if (values.length === 0) return null;
  return 10 * Math.log10(values.reduce((s, g) => s + Math.pow(10, g / 10), 0) / values.length);
}

// ---------------------------------------------------------------- validation

// Checks the parts of simulation.json the overlay uses and returns them; throws an Error naming
// the first problem (`pairs[0].early_reflections[3].points[1]: not 3 finite numbers`).
export function parseSimulation(data) {
  const fail = (where, what) => {
    throw new Error(`${where}: ${what}`);
  };
  const isObject = (x) => x !== null && typeof x === 'object' && !Array.isArray(x);
  const list = (v, where) => {
    if (v === undefined) fail(where, 'missing');
    if (!Array.isArray(v)) fail(where, 'not an array');
    return v;
  };
  const finite = (v, where) => {
    if (v === undefined) fail(where, 'missing');
    if (typeof v !== 'number' || !Number.isFinite(v)) fail(where, `not a finite number (${JSON.stringify(v)})`);
    return v;
  };
  const vec3 = (v, where) => {
    if (!Array.isArray(v) || v.length !== 3 || !v.every((x) => typeof x === 'number' && Number.isFinite(x)))
      fail(where, `not 3 finite numbers (${JSON.stringify(v)})`);
    return v;
  };
  const index = (v, n, where) => {
    if (!Number.isInteger(v) || v < 0 || v >= n) fail(where, `not an index below ${n} (${JSON.stringify(v)})`);
    return v;
  };
  // One value per band, a finite number or null (undefined).
  const perBand = (v, n, where) => {
    list(v, where);
    if (v.length !== n) fail(where, `${v.length} values for ${n} bands`);
    v.forEach((x, i) => {
      if (x !== null) finite(x, `${where}[${i}]`);
    });
    return v;
  };

  if (!isObject(data)) fail('simulation.json', 'not a JSON object');
  const bands = list(data.bands_hz, 'bands_hz');
  if (bands.length === 0) fail('bands_hz', 'empty');
  bands.forEach((b, i) => {
    if (finite(b, `bands_hz[${i}]`) <= 0) fail(`bands_hz[${i}]`, 'not a positive frequency');
  });
  const sources = list(data.sources, 'sources').map((p, i) => vec3(p, `sources[${i}]`));
  const receivers = list(data.receivers, 'receivers').map((p, i) => vec3(p, `receivers[${i}]`));
  if (sources.length === 0) fail('sources', 'empty');
  if (receivers.length === 0) fail('receivers', 'empty');
  const pairs = list(data.pairs, 'pairs').map((p, i) => {
    const where = `pairs[${i}]`;
    if (!isObject(p)) fail(where, 'not an object');
    const parameters = p.parameters;
    if (!isObject(parameters)) fail(`${where}.parameters`, parameters === undefined ? 'missing' : 'not an object');
    const values = {};
    for (const { key } of PARAMETERS) values[key] = perBand(parameters[key], bands.length, `${where}.parameters.${key}`);
    const reflections = list(p.early_reflections, `${where}.early_reflections`).map((r, k) => {
      const at = `${where}.early_reflections[${k}]`;
      if (!isObject(r)) fail(at, 'not an object');
      if (!Number.isInteger(r.order) || r.order < 0) fail(`${at}.order`, `not an order (${JSON.stringify(r.order)})`);
      const delay = finite(r.delay_s, `${at}.delay_s`);
      if (delay < 0) fail(`${at}.delay_s`, 'negative');
      const points = list(r.points, `${at}.points`).map((q, j) => vec3(q, `${at}.points[${j}]`));
      const materials = r.materials === undefined ? [] : list(r.materials, `${at}.materials`);
      if (!materials.every((m) => typeof m === 'string')) fail(`${at}.materials`, 'not a list of names');
      return {
        index: k,
        order: r.order,
        delay_s: delay,
        distance_m: typeof r.distance_m === 'number' && Number.isFinite(r.distance_m) ? r.distance_m : null,
        points,
        materials,
        gain_db: perBand(r.gain_db, bands.length, `${at}.gain_db`),
      };
    });
    return {
      source: index(p.source, sources.length, `${where}.source`),
      receiver: index(p.receiver, receivers.length, `${where}.receiver`),
      distance_m: typeof p.distance_m === 'number' && Number.isFinite(p.distance_m) ? p.distance_m : null,
      direct_visible: typeof p.direct_visible === 'boolean' ? p.direct_visible : null,
      parameters: values,
      reflections,
    };
  });
  if (pairs.length === 0) fail('pairs', 'empty');
  return { bands_hz: bands, sources, receivers, pairs };
}

// ---------------------------------------------------------------- the overlay

function labelSprite(text, color) {
  const c = document.createElement('canvas');
  const ctx = c.getContext('2d');
  const font = 'bold 44px system-ui, sans-serif';
  ctx.font = font;
  const w = Math.ceil(ctx.measureText(text).width) + 28;
  c.width = w;
  c.height = 64;
  ctx.font = font;
  ctx.fillStyle = 'rgba(255, 255, 255, 0.88)';
  ctx.beginPath();
  ctx.roundRect(2, 4, w - 4, 56, 14);
  ctx.fill();
  ctx.fillStyle = color;
  ctx.textAlign = 'center';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, w / 2, 34);
  const texture = new THREE.CanvasTexture(c);
  texture.colorSpace = THREE.SRGBColorSpace;
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: texture, depthTest: false, transparent: true }));
  sprite.userData.aspect = w / 64;
  sprite.renderOrder = 8;
  return sprite;
}

function disposeObject(object) {
  object.traverse((o) => {
    o.geometry?.dispose();
    if (o.material) {
      o.material.map?.dispose();
      o.material.dispose();
    }
  });
}

// The panel is the DOM of index.html's #sim-section; `root` the map-frame node (Z-up) the
// overlay's objects go under; `size` the map's diagonal (m) to scale the markers; `render`
// redraws. Returns the state and controls that window.__sonomap.simulation exposes.
export function createSimulationOverlay({ root, size, render }) {
  const $ = (id) => document.getElementById(id);
  const group = new THREE.Group();
  group.name = 'simulation';
  root.add(group);
  const markerGroup = new THREE.Group();
  const pathGroup = new THREE.Group();
  group.add(markerGroup, pathGroup);
  let highlightMesh = null;

  const radius = THREE.MathUtils.clamp(0.008 * size, 0.05, 0.15);
  const state = {
    state: 'none', // none | loading | ready | error
    url: null,
    error: null,
    pair: 0,
    highlighted: null,
    hiddenOrders: new Set(),
    sim: null,
    paths: [], // {line, reflection, opacity, meanGainDb}
    markers: [], // {kind, index, label, mesh, sprite}
  };

  function showSection() {
    $('sim-section').hidden = false;
  }

  function setError(message) {
    state.state = 'error';
    state.error = message;
    showSection();
    $('sim-error').textContent = `Could not show the simulation: ${message}`;
    $('sim-error').hidden = false;
    $('sim-body').hidden = true;
    $('sim-section').dataset.state = 'error';
    clearPaths();
    for (const m of state.markers) {
      disposeObject(m.mesh);
      disposeObject(m.sprite);
    }
    markerGroup.clear();
    state.markers = [];
    render();
  }

  function buildMarkers(sim) {
    const sphere = new THREE.SphereGeometry(radius, 20, 14);
    const add = (kind, index, position, color) => {
      const mesh = new THREE.Mesh(sphere, new THREE.MeshBasicMaterial({ color, depthTest: false, transparent: true }));
      mesh.renderOrder = 7;
      mesh.position.set(...position);
      const label = `${kind === 'source' ? 'S' : 'R'}${index + 1}`;
      const sprite = labelSprite(label, color);
      const h = 2.4 * radius;
      sprite.scale.set(h * sprite.userData.aspect, h, 1);
      sprite.position.set(position[0], position[1], position[2] + 2.6 * radius);
      markerGroup.add(mesh, sprite);
      state.markers.push({ kind, index, label, position, mesh, sprite });
    };
    sim.sources.forEach((p, i) => add('source', i, p, SOURCE_COLOR));
    sim.receivers.forEach((p, i) => add('receiver', i, p, RECEIVER_COLOR));
  }

  function clearPaths() {
    for (const p of state.paths) disposeObject(p.line);
    pathGroup.clear();
    state.paths = [];
    clearHighlight();
  }

  function clearHighlight() {
    if (highlightMesh) {
      disposeObject(highlightMesh);
      group.remove(highlightMesh);
      highlightMesh = null;
    }
    state.highlighted = null;
  }

  function pathPoints(pair, reflection) {
    const s = state.sim.sources[pair.source];
    const r = state.sim.receivers[pair.receiver];
    return [s, ...reflection.points, r].map((p) => new THREE.Vector3(p[0], p[1], p[2]));
  }

  function buildPaths(pair) {
    clearPaths();
    const gains = pair.reflections.map((r) => meanGainDb(r.gain_db));
    const loudest = Math.max(...gains.filter((g) => g !== null), -Infinity);
    pair.reflections.forEach((reflection, i) => {
      const g = gains[i];
      const relative = g === null || !Number.isFinite(loudest) ? -GAIN_RANGE_DB : g - loudest;
      const opacity = MIN_OPACITY + (1 - MIN_OPACITY) * THREE.MathUtils.clamp(1 + relative / GAIN_RANGE_DB, 0, 1);
      const geometry = new THREE.BufferGeometry().setFromPoints(pathPoints(pair, reflection));
      const material = new THREE.LineBasicMaterial({
        color: new THREE.Color(orderColor(reflection.order)),
        transparent: true,
        opacity,
        depthTest: false,
      });
      const line = new THREE.Line(geometry, material);
      line.renderOrder = 5;
      line.userData = { index: i, order: reflection.order };
      pathGroup.add(line);
      state.paths.push({ line, reflection, opacity, meanGainDb: g });
    });
  }

  // Path visibility and opacity from the hidden orders and the highlighted path.
  function updatePaths() {
    for (const p of state.paths) {
      p.line.visible = !state.hiddenOrders.has(p.reflection.order);
      const dim = state.highlighted !== null && state.highlighted !== p.reflection.index;
      p.line.material.opacity = dim ? Math.min(p.opacity, DIMMED_OPACITY) : p.opacity;
    }
    for (const row of document.querySelectorAll('#sim-reflections tr[data-index]')) {
      const index = Number(row.dataset.index);
      row.hidden = state.hiddenOrders.has(Number(row.dataset.order));
      row.classList.toggle('active', index === state.highlighted);
      row.setAttribute('aria-selected', String(index === state.highlighted));
    }
    render();
  }

  function highlight(index) {
    clearHighlight();
    const pair = state.sim.pairs[state.pair];
    const reflection = index === null || index === undefined ? null : pair.reflections[index];
    if (reflection && !state.hiddenOrders.has(reflection.order)) {
      state.highlighted = index;
      const points = pathPoints(pair, reflection);
      const curve = new THREE.CurvePath();
      for (let i = 1; i < points.length; i += 1) curve.add(new THREE.LineCurve3(points[i - 1], points[i]));
      const tube = new THREE.Mesh(
        new THREE.TubeGeometry(curve, 24 * (points.length - 1), 0.25 * radius, 8, false),
        new THREE.MeshBasicMaterial({ color: new THREE.Color(orderColor(reflection.order)), depthTest: false }),
      );
      tube.renderOrder = 6;
      // The reflection points as dots.
      const dot = new THREE.SphereGeometry(0.5 * radius, 12, 8);
      for (const p of points.slice(1, -1)) {
        const m = new THREE.Mesh(dot, tube.material);
        m.position.copy(p);
        m.renderOrder = 6;
        tube.add(m);
      }
      highlightMesh = tube;
      group.add(tube);
    }
    updatePaths();
  }

  const bandIndex = (sim, hz) => {
    let best = 0;
    sim.bands_hz.forEach((b, i) => {
      if (Math.abs(Math.log(b / hz)) < Math.abs(Math.log(sim.bands_hz[best] / hz))) best = i;
    });
    return best;
  };
  const fmt = (x, digits) => (x === null || x === undefined ? '–' : Number(x).toFixed(digits));
  const bandLabel = (hz) => (hz >= 1000 ? `${hz / 1000}k` : `${hz}`);
  const escape = (s) => s.replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);

  function buildOrders(pair) {
    const counts = new Map();
    for (const r of pair.reflections) counts.set(r.order, (counts.get(r.order) ?? 0) + 1);
    const orders = [...counts.keys()].sort((a, b) => a - b);
    const box = $('sim-orders');
    box.innerHTML = '';
    for (const order of orders) {
      const label = document.createElement('label');
      label.className = 'check order';
      label.innerHTML =
        `<input type="checkbox" data-testid="sim-order-${order}" data-order="${order}"${state.hiddenOrders.has(order) ? '' : ' checked'} />` +
        `<span class="line-swatch" style="background:${orderColor(order)}"></span>${orderName(order)} ` +
        `<span class="muted">(${counts.get(order)})</span>`;
      label.querySelector('input').addEventListener('change', (e) => setOrderVisible(order, e.target.checked));
      box.appendChild(label);
    }
    if (orders.length === 0) box.innerHTML = '<span class="muted">no early reflections for this pair</span>';
  }

  function buildParameters(pair) {
    const sim = state.sim;
    $('sim-parameters').innerHTML =
      `<caption>ISO 3382 parameters per octave band</caption>` +
      `<thead><tr><th>Hz</th>${PARAMETERS.map((p) => `<th>${p.label}</th>`).join('')}</tr></thead>` +
      `<tbody>${sim.bands_hz
        .map(
          (hz, b) =>
            `<tr data-testid="sim-param-row" data-band="${hz}"><th>${bandLabel(hz)}</th>` +
            PARAMETERS.map((p) => {
              const v = pair.parameters[p.key][b];
              return `<td data-testid="sim-${p.key}-${hz}">${fmt(v === null ? null : v * p.scale, p.digits)}</td>`;
            }).join('') +
            '</tr>',
        )
        .join('')}</tbody>`;
  }

  function buildReflections(pair) {
    const sim = state.sim;
    const g = bandIndex(sim, 1000);
    const table = $('sim-reflections');
    table.innerHTML =
      `<thead><tr><th>ms</th><th>order</th><th>materials</th><th>${bandLabel(sim.bands_hz[g])} dB</th></tr></thead>`;
    const body = document.createElement('tbody');
    const rows = [...pair.reflections].sort((a, b) => a.delay_s - b.delay_s);
    for (const r of rows) {
      const tr = document.createElement('tr');
      tr.setAttribute('data-testid', 'sim-reflection');
      tr.dataset.index = String(r.index);
      tr.dataset.order = String(r.order);
      tr.title = `${r.distance_m === null ? '' : `${r.distance_m.toFixed(2)} m path; `}click to highlight`;
      const materials = r.order === 0 ? 'direct sound' : r.materials.length ? r.materials.join(', ') : '–';
      tr.innerHTML =
        `<td>${fmt(1000 * r.delay_s, 1)}</td>` +
        `<td><span class="line-swatch" style="background:${orderColor(r.order)}"></span>${r.order}</td>` +
        `<td class="materials">${escape(materials)}</td>` +
        `<td data-testid="sim-reflection-gain">${fmt(r.gain_db[g], 1)}</td>`;
      tr.addEventListener('click', () => highlight(state.highlighted === r.index ? null : r.index));
      body.appendChild(tr);
    }
    table.appendChild(body);
  }

  function setPair(i) {
    const sim = state.sim;
    if (!Number.isInteger(i) || i < 0 || i >= sim.pairs.length) throw new Error(`no pair ${i}`);
    state.pair = i;
    const pair = sim.pairs[i];
    $('sim-pair').value = String(i);
    for (const m of state.markers) {
      const active = m.index === (m.kind === 'source' ? pair.source : pair.receiver);
      m.mesh.material.opacity = active ? 1 : 0.35;
      m.sprite.material.opacity = active ? 1 : 0.45;
    }
    const s = sim.sources[pair.source].map((x) => x.toFixed(2)).join(', ');
    const r = sim.receivers[pair.receiver].map((x) => x.toFixed(2)).join(', ');
    const direct = pair.direct_visible === null ? '' : pair.direct_visible ? ', direct sound visible' : ', direct sound blocked';
    $('sim-pair-summary').textContent =
      `S${pair.source + 1} (${s}) → R${pair.receiver + 1} (${r})` +
      `${pair.distance_m === null ? '' : `: ${pair.distance_m.toFixed(2)} m`}${direct}, ${pair.reflections.length} early reflections`;
    buildPaths(pair);
    buildOrders(pair);
    buildParameters(pair);
    buildReflections(pair);
    updatePaths();
  }

  function setOrderVisible(order, visible) {
    if (visible) state.hiddenOrders.delete(order);
    else state.hiddenOrders.add(order);
    const box = document.querySelector(`#sim-orders input[data-order="${order}"]`);
    if (box) box.checked = visible;
    const highlighted = state.highlighted;
    if (highlighted !== null && state.hiddenOrders.has(state.sim.pairs[state.pair].reflections[highlighted].order)) {
      highlight(null);
    } else {
      updatePaths();
    }
  }

  // Shows a parsed simulation.json (the JSON value); a malformed one gives the panel's message.
  function show(data, url) {
    state.url = url;
    let sim;
    try {
      sim = parseSimulation(data);
    } catch (e) {
      setError(`${url}: ${e.message}`);
      return;
    }
    state.sim = sim;
    state.state = 'ready';
    state.error = null;
    showSection();
    $('sim-section').dataset.state = 'ready';
    $('sim-error').hidden = true;
    $('sim-body').hidden = false;
    buildMarkers(sim);
    const select = $('sim-pair');
    select.innerHTML = sim.pairs
      .map((p, i) => `<option value="${i}">S${p.source + 1} → R${p.receiver + 1}</option>`)
      .join('');
    select.disabled = sim.pairs.length < 2;
    select.onchange = () => setPair(Number(select.value));
    setPair(0);
  }

  return {
    api: {
      get state() {
        return state.state;
      },
      get error() {
        return state.error;
      },
      get url() {
        return state.url;
      },
      get pair() {
        return state.pair;
      },
      get pairs() {
        return state.sim ? state.sim.pairs.length : 0;
      },
      get highlighted() {
        return state.highlighted;
      },
      get hiddenOrders() {
        return [...state.hiddenOrders].sort((a, b) => a - b);
      },
      // The selected pair's path polylines (the scene objects, not the list).
      paths: () =>
        state.paths.map((p) => ({
          index: p.reflection.index,
          order: p.reflection.order,
          visible: p.line.visible,
          opacity: p.line.material.opacity,
          meanGainDb: p.meanGainDb,
          vertices: p.line.geometry.getAttribute('position').count,
        })),
      markers: () => state.markers.map((m) => ({ kind: m.kind, index: m.index, label: m.label, position: m.position })),
      highlightMesh: () => Boolean(highlightMesh),
      setPair,
      setOrderVisible,
      highlight,
    },
    show,
    setError,
    setLoading(url) {
      state.state = 'loading';
      state.url = url;
    },
  };
}
