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

const hooks = window.ardopView = {
  connected: false, sceneReceived: false, posesApplied: 0, lastBusUtime: 0, lastReply: null,
  latencies: [], fps: 0, frames: 0, voxelCount: 0, plan: null, controller: null,
  estopRect: () => document.getElementById('estop').getBoundingClientRect().toJSON(),
};

// ---- three.js scene, base frame: x forward, y left, z up ------------------------------
const container = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({antialias: !testMode, preserveDrawingBuffer: testMode});
renderer.setPixelRatio(testMode ? 1 : window.devicePixelRatio);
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

// A capsule along its local z axis, centred.
function capsule(radius, length, mat) {
  const group = new THREE.Group();
  const cylinder = new THREE.Mesh(new THREE.CylinderBufferGeometry(radius, radius, length, 20), mat);
  cylinder.rotation.x = Math.PI / 2;
  group.add(cylinder);
  for (const end of [-1, 1]) {
    const ball = new THREE.Mesh(new THREE.SphereBufferGeometry(radius, 20, 12), mat);
    ball.position.z = end * length / 2;
    group.add(ball);
  }
  return group;
}

function frustum(o) {
  const far = Math.min(o.far, 2.0);  // the full depth range would hide the scene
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
  sceneRoot.add(voxels.mesh, detectionGroup, planLines, goal);
  hooks.sceneReceived = true;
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
  if (msg.set === 'robot') {
    hooks.posesApplied++;
    hooks.lastBusUtime = msg.utime;
    pendingFrameUtime = msg.utime;
  }
}

// ---- occupied voxels: one instanced mesh, updated incrementally ----------------------
const voxels = {
  capacity: 0, count: 0, mesh: null, idToIndex: new Map(), indexToId: [],
  geometry: new THREE.BoxBufferGeometry(1, 1, 1),
  material: testMode ? new THREE.MeshBasicMaterial({color: 0x9a7bd0})
                     : new THREE.MeshLambertMaterial({color: 0x9a7bd0}),
  grow(needed) {
    if (needed <= this.capacity && this.mesh) return;
    let capacity = Math.max(1024, this.capacity);
    while (capacity < needed) capacity *= 2;
    const mesh = new THREE.InstancedMesh(this.geometry, this.material, capacity);
    mesh.frustumCulled = false;
    if (this.mesh) {
      mesh.instanceMatrix.array.set(this.mesh.instanceMatrix.array.subarray(0, this.count * 16));
      sceneRoot.remove(this.mesh);
    }
    sceneRoot.add(mesh);
    this.mesh = mesh;
    this.capacity = capacity;
  },
};
voxels.grow(1024);
const voxelMatrix = new THREE.Matrix4();

function applyVoxels(view) {
  let at = 4;
  const u32 = () => { const v = view.getUint32(at, true); at += 4; return v; };
  const f32 = () => { const v = view.getFloat32(at, true); at += 4; return v; };
  const reset = u32();
  f32();  // resolution, m
  const nAdd = u32(), nRemove = u32();
  if (reset) { voxels.count = 0; voxels.idToIndex.clear(); voxels.indexToId.length = 0; }
  const removeAt = at + nAdd * 20;
  voxels.grow(voxels.count + nAdd);
  const m = voxels.mesh.instanceMatrix.array;
  for (let k = 0; k < nRemove; ++k) {
    const id = view.getUint32(removeAt + 4 * k, true);
    const index = voxels.idToIndex.get(id);
    if (index === undefined) continue;
    const last = --voxels.count;
    if (index !== last) {  // move the last instance into the hole
      m.copyWithin(index * 16, last * 16, last * 16 + 16);
      const movedId = voxels.indexToId[last];
      voxels.indexToId[index] = movedId;
      voxels.idToIndex.set(movedId, index);
    }
    voxels.indexToId.length = last;
    voxels.idToIndex.delete(id);
  }
  for (let k = 0; k < nAdd; ++k) {
    const id = u32(), x = f32(), y = f32(), z = f32(), size = f32();
    const index = voxels.count++;
    voxelMatrix.makeScale(size, size, size).setPosition(x, y, z);
    voxelMatrix.toArray(m, index * 16);
    voxels.idToIndex.set(id, index);
    voxels.indexToId[index] = id;
  }
  voxels.mesh.count = voxels.count;
  voxels.mesh.instanceMatrix.needsUpdate = true;
  hooks.voxelCount = voxels.count;
}

// ---- detections: labelled markers with their 1-sigma ellipsoid ------------------------
const detectionGroup = new THREE.Group();
function label(text) {
  const canvas = document.createElement('canvas');
  canvas.width = 256; canvas.height = 48;
  const g = canvas.getContext('2d');
  g.fillStyle = 'rgba(0,0,0,0.6)'; g.fillRect(0, 0, 256, 48);
  g.fillStyle = '#ffe060'; g.font = '28px sans-serif'; g.fillText(text, 8, 34);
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
}
function applyPlan(msg) {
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
      `mode <b>${escapeHtml(msg.mode_name)}</b>, ${msg.armed ? 'armed' : 'not armed'}<br>${faults}` +
      `trajectory ${msg.trajectory_id} ${(msg.progress * 100).toFixed(0)}%<br>` +
      `period ${(msg.period_mean_s * 1e3).toFixed(2)} ms (target ${(msg.period_target_s * 1e3).toFixed(2)}), ` +
      `jitter ${msg.jitter_ms.toFixed(2)} ms, overruns ${msg.overruns}<br>` +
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
      (Math.abs(behind) > 2 ? ` (log time, ${behind > 0 ? 'behind' : 'ahead of'} the wall clock by ${Math.abs(behind).toFixed(0)} s)` : ' (live)');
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

let goalPlaced = false, fpsFrames = 0, fpsSince = performance.now();
function frame(now) {
  requestAnimationFrame(frame);
  if (planPlaying && plan && plan.ok) {
    const fraction = Math.min(1, (now - planStart) / 1000 / Math.max(plan.duration_s, 1e-3));
    showPlanAt(fraction);
    document.getElementById('plan-time').value = fraction * 1000;
    if (fraction >= 1) planPlaying = false;
  }
  if (!goalPlaced && hooks.posesApplied > 0) { goalToGripper(); goalPlaced = true; }
  renderer.render(scene, camera);
  hooks.frames++;
  if (pendingFrameUtime) {
    // Bus time (utime, wall clock of the publisher) to this frame, ms.
    hooks.latencies.push(performance.timeOrigin + performance.now() - pendingFrameUtime / 1000);
    if (hooks.latencies.length > 10000) hooks.latencies.shift();
    pendingFrameUtime = 0;
  }
  if (++fpsFrames, now - fpsSince >= 1000) {
    hooks.fps = fpsFrames * 1000 / (now - fpsSince);
    fpsFrames = 0;
    fpsSince = now;
    updateExecute();
  }
}
connect();
requestAnimationFrame(frame);
