// ardop-view page: draws what ardop-view sends over its WebSocket (a scene
// tree once, then poses, voxels, detections, plans, status) with three.js,
// and sends the page's commands (e-stop, arm, plan, execute) back as JSON.
// All kinematics happen in ardop-view; the page only places named objects.
// Test hooks (used by tests/viewer): ?test=1 flat colours, no panel, a fixed
// camera from ?cam=x,y,z&look=x,y,z&fov=deg; window.ardopView exposes state.
'use strict';

const params = new URLSearchParams(location.search);
const testMode = params.get('test') === '1';
if (testMode) document.body.classList.add('test');

// Frames are drawn only when something changed (?render=always: every frame).
let needsRender = true;
const hooks = window.ardopView = {
  renderAlways: params.get('render') === 'always',
  renderMs: 0,  // mean time of renderer.render() in the page, ms (the GPU process works on)
  connected: false, sceneReceived: false, posesApplied: 0, lastBusUtime: 0, lastReply: null,
  latencies: [], fps: 0, frames: 0, voxelCount: 0, plan: null, controller: null,
  estopRect: () => document.getElementById('estop').getBoundingClientRect().toJSON(),
};

// ---- three.js scene, base frame: x forward, y left, z up ------------------------------
const container = document.getElementById('view');
// Software WebGL (no GPU) pays per pixel and per triangle: antialiasing only
// with ?aa=1, one pixel per CSS pixel unless ?ratio=device; see docs/performance.md.
const renderer = new THREE.WebGLRenderer({antialias: params.get('aa') === '1',
                                          preserveDrawingBuffer: testMode});
renderer.setPixelRatio(params.get('ratio') === 'device' ? window.devicePixelRatio : 1);
renderer.setClearColor(0x1b1d22);
container.appendChild(renderer.domElement);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(Number(params.get('fov') || 50), 1, 0.02, 50);
camera.up.set(0, 0, 1);
const vec = (text, fallback) => (text ? text.split(',').map(Number) : fallback);
const camPos = vec(params.get('cam'), [2.3, -1.7, 0.1]);
const camLook = vec(params.get('look'), [0.1, 0, -0.55]);
camera.position.set(camPos[0], camPos[1], camPos[2]);
const controls = new THREE.OrbitControls(camera, renderer.domElement);
controls.target.set(camLook[0], camLook[1], camLook[2]);
camera.lookAt(controls.target);
controls.update();
controls.addEventListener('change', () => { needsRender = true; });
if (testMode) controls.enabled = false;

scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 0.9));
const sun = new THREE.DirectionalLight(0xffffff, 0.6);
sun.position.set(2, -1, 3);
scene.add(sun);

function resize() {
  const w = window.innerWidth, h = window.innerHeight;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  needsRender = true;
}
window.addEventListener('resize', resize);
resize();

const colours = {left_arm: 0xe07020, right_arm: 0x2080e0, body: 0x7d8490, head: 0x404048};
function material(style, name) {
  if (style === 'ghost') {
    return new THREE.MeshBasicMaterial({color: 0xffffff, transparent: true, opacity: 0.22,
      depthWrite: false});
  }
  if (style === 'plan') {
    return new THREE.MeshBasicMaterial({color: 0x30d070, transparent: true, opacity: 0.35,
      depthWrite: false});
  }
  const colour = colours[name] || 0xaaaaaa;
  return testMode ? new THREE.MeshBasicMaterial({color: colour})
                  : new THREE.MeshLambertMaterial({color: colour});
}

// A capsule along its local z axis, centred: one lathed mesh (two hemispheres
// and the cylinder between), 12 sides, about 200 triangles.
function capsule(radius, length, mat) {
  const outline = [];
  const kArcSteps = 4;
  for (let i = 0; i <= kArcSteps; ++i) {  // bottom hemisphere, from the pole
    const a = -Math.PI / 2 + (i / kArcSteps) * Math.PI / 2;
    outline.push(new THREE.Vector2(radius * Math.cos(a), -length / 2 + radius * Math.sin(a)));
  }
  for (let i = 0; i <= kArcSteps; ++i) {  // top hemisphere, to the pole
    const a = (i / kArcSteps) * Math.PI / 2;
    outline.push(new THREE.Vector2(radius * Math.cos(a), length / 2 + radius * Math.sin(a)));
  }
  const mesh = new THREE.Mesh(new THREE.LatheBufferGeometry(outline, 12), mat);
  mesh.geometry.rotateX(Math.PI / 2);  // lathe axis y -> z
  const group = new THREE.Group();
  group.add(mesh);
  return group;
}

function frustum(o) {
  const far = Math.min(o.far, 1.0);  // m; the full depth range would hide the scene
  const corners = (d) => [[0, 0], [o.width, 0], [o.width, o.height], [0, o.height]].map(
      ([u, v]) => [(u - o.cx) / o.fx * d, (v - o.cy) / o.fy * d, d]);
  const n = corners(o.near), f = corners(far);
  const points = [];
  for (let i = 0; i < 4; ++i) {
    points.push([0, 0, 0], f[i], n[i], n[(i + 1) % 4], f[i], f[(i + 1) % 4]);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(points.flat(), 3));
  return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({color: 0x88ccff}));
}

let objects = new Map();  // path -> Object3D
const sceneRoot = new THREE.Group();
scene.add(sceneRoot);

function setPose(object, p) {
  object.position.set(p[0], p[1], p[2]);
  object.quaternion.set(p[4], p[5], p[6], p[3]);  // three.js: x y z w
}

function buildScene(msg) {
  sceneRoot.remove(...sceneRoot.children);
  objects = new Map();
  for (const o of msg.objects) {
    let object;
    if (o.kind === 'capsule') object = capsule(o.radius, o.length, material(o.style, o.material));
    else if (o.kind === 'box') {
      object = new THREE.Mesh(new THREE.BoxBufferGeometry(o.size[0], o.size[1], o.size[2]),
                              material(o.style, o.material));
    } else if (o.kind === 'axes') object = new THREE.AxesHelper(o.size);
    else if (o.kind === 'frustum') object = frustum(o);
    else continue;
    if (o.path.startsWith('/ghost/') || o.path.startsWith('/plan/')) object.visible = false;
    if (testMode && (o.kind === 'axes' || o.kind === 'frustum')) object.visible = false;
    object.name = o.path;
    objects.set(o.path, object);
    sceneRoot.add(object);
  }
  for (const [path, pose] of Object.entries(msg.poses)) {
    if (objects.has(path)) setPose(objects.get(path), pose);
  }
  if (!testMode) {
    let bottom = 0;
    for (const o of msg.objects) {
      if (o.kind === 'box' && msg.poses[o.path]) {
        bottom = Math.min(bottom, msg.poses[o.path][2] - o.size[2] / 2);
      }
    }
    const grid = new THREE.GridHelper(4, 40, 0x555566, 0x33343c);
    grid.rotation.x = Math.PI / 2;
    grid.position.z = bottom;
    sceneRoot.add(grid);
  }
  goalBounds = msg.goal_bounds;
  sceneRoot.add(voxels.mesh, detectionGroup, planLines, goal, trueObjects.group);
  hooks.sceneReceived = true;
  needsRender = true;
}

let pendingFrameUtime = 0;
function applyPoses(msg) {
  const show = msg.set === 'ghost';
  for (const [path, pose] of Object.entries(msg.p)) {
    const object = objects.get(path);
    if (!object) continue;
    setPose(object, pose);
    if (show) object.visible = true;
  }
  if (show && msg.objects) applyTrueObjects(msg.objects);
  needsRender = true;
  if (msg.set === 'robot') {
    hooks.posesApplied++;
    hooks.lastBusUtime = msg.utime;
    pendingFrameUtime = msg.utime;
  }
}

// ---- the simulator's true objects (SIM_GROUND_TRUTH): faint labelled points ----------
const trueObjects = {group: new THREE.Group(), markers: new Map()};
function applyTrueObjects(items) {
  const seen = new Set();
  for (const item of items) {
    let marker = trueObjects.markers.get(item.name);
    if (!marker) {
      marker = new THREE.Group();
      marker.add(new THREE.Mesh(new THREE.OctahedronBufferGeometry(0.012),
          new THREE.MeshBasicMaterial({color: 0xffffff, wireframe: true, transparent: true,
                                       opacity: 0.6})));
      const tag = label(`true ${item.name}`, '#dddddd');
      tag.position.z = 0.035;
      marker.add(tag);
      trueObjects.markers.set(item.name, marker);
      trueObjects.group.add(marker);
    }
    marker.position.fromArray(item.position);
    seen.add(item.name);
  }
  for (const [name, marker] of trueObjects.markers) {
    if (!seen.has(name)) { trueObjects.group.remove(marker); trueObjects.markers.delete(name); }
  }
  hooks.trueObjects = seen.size;
}

// ---- occupied voxels: only their visible faces, merged into large quads --------------
// ardop-view sends additions and removals by id. The page keeps the set and,
// when it changed, rebuilds one mesh of the faces between occupied and free
// space, merging coplanar neighbours into rectangles (greedy meshing). A map
// of surfaces (what a depth camera sees) becomes a few thousand triangles
// instead of 12 per voxel: software WebGL spends its time per triangle.
const voxels = {
  byId: new Map(),      // id -> {size, key}
  classes: new Map(),   // voxel size (m) -> Set of integer cell keys
  count: 0, quads: 0, dirty: false,
  mesh: new THREE.Mesh(new THREE.BufferGeometry(),
      testMode ? new THREE.MeshBasicMaterial({color: 0x9a7bd0})
               : new THREE.MeshLambertMaterial({vertexColors: THREE.VertexColors})),
};
voxels.mesh.frustumCulled = false;
const kCellOffset = 32768, kCellSpan = 65536;  // cells -32768..32767 per axis
const cellKey = (i, j, k) => ((i + kCellOffset) * kCellSpan + (j + kCellOffset)) * kCellSpan +
                             (k + kCellOffset);

function applyVoxels(view) {
  let at = 4;
  const u32 = () => { const v = view.getUint32(at, true); at += 4; return v; };
  const f32 = () => { const v = view.getFloat32(at, true); at += 4; return v; };
  const reset = u32();
  f32();  // resolution, m
  const nAdd = u32(), nRemove = u32();
  if (reset) { voxels.byId.clear(); voxels.classes.clear(); }
  const removeAt = at + nAdd * 20;
  for (let k = 0; k < nAdd; ++k) {
    const id = u32(), x = f32(), y = f32(), z = f32(), size = f32();
    const cells = voxels.classes.get(size) || new Set();
    voxels.classes.set(size, cells);
    // Cell indices of the centre: centres sit at (index + 0.5) * size.
    const key = cellKey(Math.floor(x / size), Math.floor(y / size), Math.floor(z / size));
    cells.add(key);
    voxels.byId.set(id, {size, key});
  }
  for (let k = 0; k < nRemove; ++k) {
    const id = view.getUint32(removeAt + 4 * k, true);
    const voxel = voxels.byId.get(id);
    if (!voxel) continue;
    voxels.classes.get(voxel.size).delete(voxel.key);
    voxels.byId.delete(id);
  }
  voxels.count = voxels.byId.size;
  voxels.dirty = true;
  hooks.voxelCount = voxels.count;
  needsRender = true;
}

// Height colours (blue low, yellow high), as rviz colours an OctoMap by z.
function heightColour(z, out) {
  const t = Math.min(1, Math.max(0, (z + 1.6) / 1.6));
  out.setHSL(0.66 - 0.5 * t, 0.65, 0.45 + 0.15 * t);
  return out;
}

function rebuildVoxelMesh() {
  voxels.dirty = false;
  const positions = [], normals = [], colours = [];
  const colour = new THREE.Color();
  let quads = 0;
  for (const [size, cells] of voxels.classes) {
    // Faces of this size class whose neighbour cell is free, grouped by
    // direction and slice; each slice is merged into rectangles.
    for (let axis = 0; axis < 3; ++axis) {
      const u = (axis + 1) % 3, v = (axis + 2) % 3;
      for (const side of [-1, 1]) {
        const slices = new Map();  // layer -> Set of keys of (a, b) in the face plane
        const step = [0, 0, 0];
        step[axis] = side;
        for (const key of cells) {
          const k = key % kCellSpan, rest = (key - k) / kCellSpan;
          const j = rest % kCellSpan, i = (rest - j) / kCellSpan;
          const c = [i - kCellOffset, j - kCellOffset, k - kCellOffset];
          if (cells.has(cellKey(c[0] + step[0], c[1] + step[1], c[2] + step[2]))) continue;
          let slice = slices.get(c[axis]);
          if (!slice) slices.set(c[axis], slice = new Set());
          slice.add((c[u] + kCellOffset) * kCellSpan + (c[v] + kCellOffset));
        }
        for (const [layer, faces] of slices) {
          const sorted = Array.from(faces).sort((p, q) => p - q);
          for (const start of sorted) {
            if (!faces.has(start)) continue;  // already merged into a rectangle
            const b0 = start % kCellSpan, a0 = (start - b0) / kCellSpan;
            let nb = 1;
            while (faces.has(a0 * kCellSpan + b0 + nb)) ++nb;
            let na = 1;
            for (;; ++na) {
              let full = true;
              for (let b = 0; b < nb && full; ++b) full = faces.has((a0 + na) * kCellSpan + b0 + b);
              if (!full) break;
            }
            for (let a = 0; a < na; ++a) {
              for (let b = 0; b < nb; ++b) faces.delete((a0 + a) * kCellSpan + b0 + b);
            }
            // The rectangle's corners, counter-clockwise seen from outside.
            const plane = (layer + (side > 0 ? 1 : 0)) * size;
            const ua = (a0 - kCellOffset) * size, ub = ua + na * size;
            const va = (b0 - kCellOffset) * size, vb = va + nb * size;
            const corners = side > 0 ? [[ua, va], [ub, va], [ub, vb], [ua, vb]]
                                     : [[ua, va], [ua, vb], [ub, vb], [ub, va]];
            const p = corners.map(([cu, cv]) => {
              const point = [0, 0, 0];
              point[axis] = plane; point[u] = cu; point[v] = cv;
              return point;
            });
            for (const index of [0, 1, 2, 0, 2, 3]) {
              positions.push(p[index][0], p[index][1], p[index][2]);
              normals.push(step[0], step[1], step[2]);
              heightColour(p[index][2], colour);
              colours.push(colour.r, colour.g, colour.b);
            }
            ++quads;
          }
        }
      }
    }
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  geometry.setAttribute('normal', new THREE.Float32BufferAttribute(normals, 3));
  geometry.setAttribute('color', new THREE.Float32BufferAttribute(colours, 3));
  voxels.mesh.geometry.dispose();
  voxels.mesh.geometry = geometry;
  voxels.quads = quads;
  hooks.voxelQuads = quads;
  hooks.voxelMeshesBuilt = (hooks.voxelMeshesBuilt || 0) + 1;
}

// ---- detections: labelled markers with their 1-sigma ellipsoid ------------------------
const detectionGroup = new THREE.Group();
function label(text, colour = '#ffe060') {
  const canvas = document.createElement('canvas');
  canvas.width = 256; canvas.height = 48;
  const g = canvas.getContext('2d');
  g.fillStyle = 'rgba(0,0,0,0.6)'; g.fillRect(0, 0, 256, 48);
  g.fillStyle = colour; g.font = '28px sans-serif'; g.fillText(text, 8, 34);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({map: new THREE.CanvasTexture(canvas),
    depthTest: false}));
  sprite.scale.set(0.16, 0.03, 1);
  return sprite;
}
function applyDetections(msg) {
  detectionGroup.remove(...detectionGroup.children);
  const lines = [];
  for (const d of msg.items) {
    const marker = new THREE.Mesh(new THREE.SphereBufferGeometry(0.015, 12, 8),
                                  new THREE.MeshBasicMaterial({color: 0xffe060}));
    marker.position.fromArray(d.position);
    const ellipsoid = new THREE.Mesh(new THREE.SphereBufferGeometry(1, 16, 10),
        new THREE.MeshBasicMaterial({color: 0xffe060, wireframe: true, transparent: true, opacity: 0.5}));
    ellipsoid.position.fromArray(d.position);
    ellipsoid.quaternion.set(d.quat[1], d.quat[2], d.quat[3], d.quat[0]);
    ellipsoid.scale.set(...d.sigma.map((s) => Math.max(s, 0.003)));
    const tag = label(`${d.label} ${d.confidence.toFixed(2)}`);
    tag.position.set(d.position[0], d.position[1], d.position[2] + 0.05);
    detectionGroup.add(marker, ellipsoid, tag);
    lines.push(`${d.label} ${(d.confidence * 100).toFixed(0)}% at ${d.position.map((v) => v.toFixed(2)).join(', ')}`);
  }
  hooks.detectionCount = msg.items.length;
  needsRender = true;
  document.getElementById('detections').textContent = lines.length ? lines.join('\n') : 'no detections';
}

function applyThumbnail(view, buffer) {
  const format = view.getUint32(4, true), w = view.getUint32(8, true), h = view.getUint32(12, true);
  const canvas = document.getElementById('thumbnail');
  const g = canvas.getContext('2d');
  if (format === 0) {
    canvas.width = w; canvas.height = h;
    const image = g.createImageData(w, h);
    const rgb = new Uint8Array(buffer, 16);
    for (let i = 0, j = 0; i < w * h; ++i) {
      image.data[4 * i] = rgb[j++]; image.data[4 * i + 1] = rgb[j++];
      image.data[4 * i + 2] = rgb[j++]; image.data[4 * i + 3] = 255;
    }
    g.putImageData(image, 0, 0);
  } else {
    const blob = new Blob([new Uint8Array(buffer, 16)], {type: format === 1 ? 'image/jpeg' : 'image/png'});
    createImageBitmap(blob).then((bitmap) => {
      canvas.width = 160; canvas.height = Math.round(160 * bitmap.height / bitmap.width);
      g.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    }).catch(() => {});
  }
}

// ---- the last plan: gripper path, playable arm poses ----------------------------------
const planLines = new THREE.Group();
let plan = null, planPlaying = false, planStart = 0;
function showPlanAt(fraction) {
  if (!plan || !plan.samples) return;
  const samples = plan.samples;
  const k = Math.min(samples.length - 1, Math.round(fraction * (samples.length - 1)));
  for (const [path, pose] of Object.entries(samples[k].p)) {
    const object = objects.get(path);
    if (object) { setPose(object, pose); object.visible = true; }
  }
  needsRender = true;
}
function applyPlan(msg) {
  needsRender = true;
  plan = msg;
  hooks.plan = msg;
  planLines.remove(...planLines.children);
  for (const [path, object] of objects) if (path.startsWith('/plan/')) object.visible = false;
  const text = document.getElementById('plan');
  if (!msg.ok) {
    text.innerHTML = `<span class="fault">plan failed:</span> ${escapeHtml(msg.error)}`;
    updateExecute();
    return;
  }
  for (const points of Object.values(msg.path)) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(points.flat(), 3));
    planLines.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({color: 0x30ff90})));
  }
  text.textContent = `${msg.source === 'trajectory' ? 'trajectory' : 'plan'} ` +
      `${msg.trajectory_id}: ${msg.duration_s.toFixed(2)} s, ${Object.keys(msg.path).join('+')} arm` +
      (msg.executed ? ' (executed)' : msg.executable ? ' (not executed)' : '');
  showPlanAt(1);
  document.getElementById('plan-time').value = 1000;
  updateExecute();
}

// ---- goal marker (drag to plan) --------------------------------------------------------
let goalBounds = null;
const goal = new THREE.Mesh(new THREE.SphereBufferGeometry(0.025, 16, 12),
                            new THREE.MeshBasicMaterial({color: 0xffee00}));
goal.visible = !testMode;
const dragger = new THREE.TransformControls(camera, renderer.domElement);
dragger.attach(goal);
dragger.setSize(0.6);
if (!testMode) scene.add(dragger);
dragger.addEventListener('change', () => { needsRender = true; });
dragger.addEventListener('dragging-changed', (event) => {
  controls.enabled = !event.value;
  if (!event.value) requestPlan();
});
function goalToGripper() {
  const eef = objects.get(`/robot/${document.getElementById('goal-arm').value}/eef`);
  if (eef) goal.position.copy(eef.position);
}
function requestPlan() {
  const p = goal.position;
  send({type: 'plan', arm: document.getElementById('goal-arm').value, position: [p.x, p.y, p.z]});
}

// ---- panels ----------------------------------------------------------------------------
function escapeHtml(text) {
  return String(text).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
}
let controller = null, controllerSeen = 0;
function applyController(msg) {
  controller = msg;
  controllerSeen = performance.now();
  hooks.controller = msg;
  const faults = msg.faults.length ? `<span class="fault">faults: ${escapeHtml(msg.faults.join(', '))}</span> ${escapeHtml(msg.fault_text)}<br>` : '';
  document.getElementById('controller').innerHTML =
      `mode <b>${escapeHtml(msg.mode_name)}</b>, ${msg.armed ? 'armed' : 'not armed'}` +
      `${msg.estop_engaged ? ', <span class="fault">e-stop latched</span>' : ''}<br>${faults}` +
      `trajectory ${msg.trajectory_id} ${(msg.progress * 100).toFixed(0)}%<br>` +
      `period ${(msg.period_mean_s * 1e3).toFixed(2)} ms (target ${(msg.period_target_s * 1e3).toFixed(2)}), ` +
      `jitter p99 ${msg.jitter_p99_us.toFixed(0)} µs (max ${msg.jitter_max_us.toFixed(0)}), overruns ${msg.overruns}<br>` +
      `link ${['down', 'up', 'degraded'][msg.link_state] || msg.link_state}, ` +
      `${msg.supply_voltage.toFixed(1)} V, frame errors ${msg.frame_errors}`;
  document.getElementById('progress').style.width = `${(msg.progress * 100).toFixed(1)}%`;
  updateExecute();
}
function updateExecute() {
  const armed = controller && controller.armed && performance.now() - controllerSeen < 1500 &&
                (controller.mode === 1 || controller.mode === 2);
  document.getElementById('execute').disabled = !(plan && plan.ok && plan.executable && armed);
}
function applyHealth(msg) {
  const stateNames = ['starting', 'running', 'degraded', 'stopping', 'fault'];
  let html = '<tr><th>process</th><th>state</th><th>in (Hz)</th><th>err</th><th>drop</th></tr>';
  for (const p of msg.processes) {
    const rates = p.channels.filter((c) => c.rate_hz > 0.05)
        .map((c) => `${escapeHtml(c.name.replace(/^ARDOP_/, ''))} ${c.rate_hz.toFixed(1)}`).join('<br>');
    html += `<tr title="${escapeHtml(p.status)}"><td>${escapeHtml(p.process)}<br><small>${escapeHtml(p.host)}:${p.pid}` +
        `${p.age_s > 3 ? ` silent ${p.age_s.toFixed(0)} s` : ''}</small></td>` +
        `<td class="state-${p.state}">${stateNames[p.state] || p.state}</td><td>${rates}</td>` +
        `<td>${p.decode_errors}</td><td>${p.dropped}</td></tr>`;
  }
  document.getElementById('health').innerHTML = html;
}
function applyClock(msg) {
  if (!msg.bus_utime) return;
  const bus = new Date(msg.bus_utime / 1000);
  const behind = (msg.wall_utime - msg.bus_utime) / 1e6;
  document.getElementById('clock').textContent = `bus time ${bus.toISOString().replace('T', ' ')}` +
      (Math.abs(behind) > 2 ? ` (a log's or the simulator's time: ${behind > 0 ? 'behind' : 'ahead of'} the wall clock by ${Math.abs(behind).toFixed(0)} s)` : ' (live)');
  hooks.clock = msg;
}

// ---- connection ------------------------------------------------------------------------
let socket = null;
function send(command) {
  if (socket && socket.readyState === WebSocket.OPEN) {
    socket.send(JSON.stringify(command));
    return true;
  }
  document.getElementById('reply').textContent = 'not connected: command not sent';
  return false;
}
function connect() {
  const token = params.get('token');
  socket = new WebSocket(`ws://${location.host}/ws${token ? `?token=${encodeURIComponent(token)}` : ''}`);
  socket.binaryType = 'arraybuffer';
  const status = document.getElementById('connection');
  socket.onopen = () => {
    hooks.connected = true;
    status.textContent = 'connected'; status.className = 'good';
  };
  socket.onclose = () => {
    hooks.connected = false;
    status.textContent = 'disconnected: retrying'; status.className = 'bad';
    setTimeout(connect, 1000);
  };
  socket.onmessage = (event) => {
    if (event.data instanceof ArrayBuffer) {
      const view = new DataView(event.data);
      const kind = view.getUint32(0, true);
      if (kind === 1) applyVoxels(view);
      else if (kind === 2) applyThumbnail(view, event.data);
      return;
    }
    const msg = JSON.parse(event.data);
    switch (msg.type) {
      case 'scene': buildScene(msg); break;
      case 'poses': applyPoses(msg); break;
      case 'detections': applyDetections(msg); break;
      case 'plan': applyPlan(msg); break;
      case 'controller': applyController(msg); break;
      case 'health': applyHealth(msg); break;
      case 'clock': applyClock(msg); break;
      case 'server':
        document.getElementById('server').textContent = `refused/dropped: ${Object.entries(msg.counters)
            .filter(([k, v]) => v && !['connections', 'pages_served', 'commands', 'clients'].includes(k))
            .map(([k, v]) => `${k} ${v}`).join(', ') || 'none'}`;
        break;
      case 'reply':
        hooks.lastReply = msg;
        document.getElementById('reply').textContent = `${msg.ok ? '' : 'refused: '}${msg.message}`;
        if (msg.command === 'execute' && msg.ok && plan) { plan.executable = false; updateExecute(); }
        break;
    }
  };
}

document.getElementById('estop').addEventListener('click', () => {
  if (send({type: 'estop'})) document.getElementById('reply').textContent = 'E-STOP sent';
});
document.getElementById('estop-release').addEventListener('click', () => send({type: 'estop_release'}));
document.getElementById('arm').addEventListener('click', () => send({type: 'arm', arm: true}));
document.getElementById('disarm').addEventListener('click', () => send({type: 'arm', arm: false}));
document.getElementById('goal-reset').addEventListener('click', goalToGripper);
document.getElementById('goal-arm').addEventListener('change', goalToGripper);
document.getElementById('plan-button').addEventListener('click', requestPlan);
document.getElementById('execute').addEventListener('click', () => {
  if (plan && plan.ok) send({type: 'execute', request_id: plan.request_id});
});
document.getElementById('plan-time').addEventListener('input', (e) => {
  planPlaying = false;
  showPlanAt(e.target.value / 1000);
});
document.getElementById('plan-play').addEventListener('click', () => {
  planPlaying = true;
  planStart = performance.now();
});

let goalPlaced = false, fpsFrames = 0, fpsSince = performance.now(), renderTotalMs = 0;
function frame(now) {
  requestAnimationFrame(frame);
  if (planPlaying && plan && plan.ok) {
    const fraction = Math.min(1, (now - planStart) / 1000 / Math.max(plan.duration_s, 1e-3));
    showPlanAt(fraction);
    document.getElementById('plan-time').value = fraction * 1000;
    if (fraction >= 1) planPlaying = false;
  }
  if (!goalPlaced && hooks.posesApplied > 0) {
    goalToGripper();
    goalPlaced = true;
    hooks.goal = {placed: true};
  }
  if (voxels.dirty) { rebuildVoxelMesh(); needsRender = true; }
  if (now - fpsSince >= 1000) {
    hooks.fps = fpsFrames * 1000 / (now - fpsSince);
    hooks.renderMs = fpsFrames ? renderTotalMs / fpsFrames : 0;
    fpsFrames = 0;
    renderTotalMs = 0;
    fpsSince = now;
    updateExecute();
  }
  if (!needsRender && !hooks.renderAlways) return;
  needsRender = false;
  const start = performance.now();
  renderer.render(scene, camera);
  renderTotalMs += performance.now() - start;
  hooks.frames++;
  fpsFrames++;
  if (pendingFrameUtime) {
    // Bus time (utime, wall clock of the publisher) to this frame, ms.
    hooks.latencies.push(performance.timeOrigin + performance.now() - pendingFrameUtime / 1000);
    if (hooks.latencies.length > 10000) hooks.latencies.shift();
    pendingFrameUtime = 0;
  }
}
connect();
requestAnimationFrame(frame);
