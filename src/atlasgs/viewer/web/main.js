// atlasgs viewer page: the mesh (RGB, normal or error colours, the GT beside it), the splats (Spark)
// and the cameras of a run, with orbit controls. `atlasgs view` writes index.html, this script
// (bundled with three.js and Spark into one classic script, so that the page opens from file://,
// where module scripts and fetch() are refused) and data.js, which sets window.ATLASGS_VIEWER_DATA.
//
// The page reports to its tests through window.atlasgsViewer: `ready` once every layer is built and
// a few frames are drawn, `error` when something failed, `stats` (frame time, layer sizes).
import { SparkRenderer, SplatMesh } from '@sparkjsdev/spark';
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const api = { ready: false, error: null, stats: {} };
window.atlasgsViewer = api;

function fail(message) {
  api.error = String(message);
  const box = document.getElementById('error');
  if (box) {
    box.textContent = 'viewer error: ' + api.error;
    box.style.display = 'block';
  }
  console.error('atlasgs viewer:', api.error);
}
window.addEventListener('error', (e) => fail(e.message));
window.addEventListener('unhandledrejection', (e) => fail(e.reason && e.reason.message ? e.reason.message : e.reason));

function decodeBase64(text) {
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
  return bytes;
}
const vec = (a) => new THREE.Vector3(a[0], a[1], a[2]);

// Vertex colours are display (sRGB) values, as the renders and the report's colour bar: the page
// draws them as they are, without three's linear-to-sRGB output conversion.
THREE.ColorManagement.enabled = false;

function meshGeometry(layer) {
  const g = new THREE.BufferGeometry();
  const positions = new Float32Array(decodeBase64(layer.positions).buffer);
  g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  g.setIndex(new THREE.BufferAttribute(new Uint32Array(decodeBase64(layer.indices).buffer), 1));
  g.computeVertexNormals();
  const colors = {};
  for (const [name, b64] of Object.entries(layer.colors || {})) {
    const u8 = decodeBase64(b64);
    const f = new Float32Array(u8.length);
    for (let i = 0; i < u8.length; ++i) f[i] = u8[i] / 255;
    colors[name] = f;
  }
  // Normal colours: (1 + n) / 2 of the world-space vertex normal.
  const n = g.getAttribute('normal').array;
  const normalColors = new Float32Array(n.length);
  for (let i = 0; i < n.length; ++i) normalColors[i] = 0.5 * (1 + n[i]);
  colors.normal = normalColors;
  colors.gray = new Float32Array(n.length).fill(0.72);
  g.setAttribute('color', new THREE.BufferAttribute(new Float32Array(n.length), 3));
  return { geometry: g, colors };
}

function setColors(entry, mode) {
  const source = entry.colors[mode] || entry.colors.rgb || entry.colors.normal;
  const attribute = entry.geometry.getAttribute('color');
  attribute.array.set(source);
  attribute.needsUpdate = true;
}

function frustumLines(cameras, size) {
  const pos = [];
  const col = [];
  const palette = { train: [1.0, 0.55, 0.1], test: [0.1, 0.8, 1.0] };
  for (const c of cameras) {
    const R = c.world_from_cam; // row-major 3x3, columns = camera x (right), y (down), z (forward)
    const o = c.centre;
    const corner = (u, v) => {
      const x = ((u - c.cx) / c.fx) * size;
      const y = ((v - c.cy) / c.fy) * size;
      const z = size;
      return [
        o[0] + R[0] * x + R[1] * y + R[2] * z,
        o[1] + R[3] * x + R[4] * y + R[5] * z,
        o[2] + R[6] * x + R[7] * y + R[8] * z,
      ];
    };
    const k = [corner(0, 0), corner(c.width, 0), corner(c.width, c.height), corner(0, c.height)];
    const color = palette[c.split] || palette.train;
    for (let i = 0; i < 4; ++i) {
      pos.push(...o, ...k[i], ...k[i], ...k[(i + 1) % 4]);
      for (let j = 0; j < 4; ++j) col.push(...color);
    }
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  g.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
  return new THREE.LineSegments(g, new THREE.LineBasicMaterial({ vertexColors: true }));
}

// Splats above `height` (along up) are left out: from outside a room the ceiling hides the rest.
// The .splat records are 32 bytes: position (3 float32) first.
function splatsBelow(bytes, up, height) {
  const count = bytes.length / 32;
  const f = new Float32Array(bytes.buffer, bytes.byteOffset, count * 8);
  const out = new Uint8Array(bytes.length);
  let kept = 0;
  for (let i = 0; i < count; ++i) {
    const h = up.x * f[8 * i] + up.y * f[8 * i + 1] + up.z * f[8 * i + 2];
    if (h <= height) out.set(bytes.subarray(32 * i, 32 * i + 32), 32 * kept++);
  }
  return out.subarray(0, 32 * kept);
}

function drawColorBar(canvas, bar) {
  const ctx = canvas.getContext('2d');
  const grad = ctx.createLinearGradient(0, 0, canvas.width, 0);
  for (const [t, r, g, b] of bar.stops) grad.addColorStop(t, `rgb(${r},${g},${b})`);
  ctx.fillStyle = grad;
  ctx.fillRect(0, 0, canvas.width, canvas.height);
}

async function main() {
  const data = window.ATLASGS_VIEWER_DATA;
  if (!data) throw new Error('data.js did not load (window.ATLASGS_VIEWER_DATA is missing)');
  const ui = (id) => document.getElementById(id);
  const canvas = ui('view');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  renderer.setPixelRatio(1);
  renderer.localClippingEnabled = true;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(data.background || '#202428');
  const up = vec(data.view.up).normalize();
  const camera = new THREE.PerspectiveCamera(data.view.fov_deg, 1, data.view.near, data.view.far);
  camera.up.copy(up);
  camera.position.copy(vec(data.view.eye));
  const controls = new OrbitControls(camera, canvas);
  controls.target.copy(vec(data.view.target));
  controls.update();

  // Lighting for the shaded modes: soft ambient plus a light at the camera.
  scene.add(new THREE.AmbientLight(0xffffff, 0.55));
  const headlight = new THREE.DirectionalLight(0xffffff, 0.6);
  scene.add(headlight);
  scene.add(headlight.target);

  const cut = new THREE.Plane(up.clone().negate(), data.view.cut_height);
  const layers = {};
  const makeMesh = (layer) => {
    const entry = meshGeometry(layer);
    entry.material = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.FrontSide, clippingPlanes: [cut] });
    entry.mesh = new THREE.Mesh(entry.geometry, entry.material);
    scene.add(entry.mesh);
    return entry;
  };
  if (data.mesh) layers.mesh = makeMesh(data.mesh);
  if (data.gt) {
    layers.gt = makeMesh(data.gt);
    layers.gt.mesh.position.copy(vec(data.gt.offset));
  }
  let cameraLines = null;
  if (data.cameras && data.cameras.length) {
    cameraLines = frustumLines(data.cameras, data.view.frustum_size);
    scene.add(cameraLines);
  }

  // Splats: Spark sorts and draws them; rebuilt from the filtered records when the cut moves.
  let splatMesh = null;
  const spark = new SparkRenderer({ renderer });
  scene.add(spark);
  const splatBytes = data.splats ? decodeBase64(data.splats.bytes) : null;
  async function buildSplats() {
    if (!splatBytes) return;
    if (splatMesh) {
      scene.remove(splatMesh);
      splatMesh.dispose();
    }
    const bytes = splatsBelow(splatBytes, up, cutHeight());
    splatMesh = new SplatMesh({ fileBytes: bytes.slice().buffer, fileType: 'splat' });
    scene.add(splatMesh);
    await splatMesh.initialized;
    api.stats.splats_drawn = bytes.length / 32;
    applyUi();
  }

  const heightRange = data.view.height_range;
  function cutHeight() {
    const t = Number(ui('cut').value) / 1000;
    return heightRange[0] + t * (heightRange[1] - heightRange[0]);
  }
  ui('cut').value = String(Math.round((1000 * (data.view.cut_height - heightRange[0])) / (heightRange[1] - heightRange[0])));

  function radio(name) {
    const el = document.querySelector(`input[name="${name}"]:checked`);
    return el ? el.value : null;
  }
  function applyUi() {
    const layer = radio('layer');
    const colorMode = radio('color');
    // RGB vertex colours already hold the light of the photographs: drawn unlit.
    const shaded = ui('shading').checked && colorMode !== 'rgb';
    cut.constant = cutHeight();
    for (const key of ['mesh', 'gt']) {
      const entry = layers[key];
      if (!entry) continue;
      entry.mesh.visible = (layer === 'mesh' || layer === 'both') && (key === 'mesh' || ui('gt').checked);
      // The GT has no colours of its own: grey, or its normals in the normal mode.
      setColors(entry, key === 'gt' ? (colorMode === 'normal' ? 'normal' : 'gray') : colorMode);
      const wanted = shaded ? 'MeshLambertMaterial' : 'MeshBasicMaterial';
      if (entry.material.type !== wanted) {
        entry.material.dispose();
        entry.material = shaded
          ? new THREE.MeshLambertMaterial({ vertexColors: true, clippingPlanes: [cut] })
          : new THREE.MeshBasicMaterial({ vertexColors: true, clippingPlanes: [cut] });
        entry.mesh.material = entry.material;
      }
      entry.material.side = ui('cull').checked ? THREE.FrontSide : THREE.DoubleSide;
      entry.material.needsUpdate = true;
    }
    if (splatMesh) splatMesh.visible = layer === 'splats' || layer === 'both';
    if (cameraLines) cameraLines.visible = ui('cameras').checked;
    ui('colorbar-box').style.display = colorMode === 'error' && data.error_scale ? 'block' : 'none';
  }

  // Controls: disable what the data does not have.
  if (!data.mesh) for (const v of ['mesh', 'both']) ui('layer-' + v).disabled = true;
  if (!data.splats) for (const v of ['splats', 'both']) ui('layer-' + v).disabled = true;
  if (!data.mesh && data.splats) ui('layer-splats').checked = true;
  if (!data.gt) {
    ui('gt').disabled = true;
    ui('color-error').disabled = true;
  }
  if (data.error_scale) {
    drawColorBar(ui('colorbar'), data.error_scale);
    ui('colorbar-max').textContent = data.error_scale.max_label;
  }
  for (const el of document.querySelectorAll('#panel input')) el.addEventListener('change', applyUi);
  let cutTimer = null;
  ui('cut').addEventListener('input', () => {
    applyUi();
    clearTimeout(cutTimer);
    cutTimer = setTimeout(() => buildSplats().catch(fail), 250);
  });
  const select = ui('viewpoint');
  data.cameras.forEach((c, i) => {
    const o = document.createElement('option');
    o.value = String(i);
    o.textContent = `${c.split} ${c.name}`;
    select.appendChild(o);
  });
  select.addEventListener('change', () => {
    if (select.value === 'overview') {
      camera.position.copy(vec(data.view.eye));
      controls.target.copy(vec(data.view.target));
      camera.fov = data.view.fov_deg;
    } else {
      // An OpenCV camera (x right, y down, z forward) seen by three's camera (x right, y up, -z forward).
      const c = data.cameras[Number(select.value)];
      const R = c.world_from_cam;
      const forward = new THREE.Vector3(R[2], R[5], R[8]);
      camera.position.copy(vec(c.centre));
      controls.target.copy(vec(c.centre).addScaledVector(forward, data.view.frustum_size * 4));
      camera.fov = (2 * Math.atan(c.height / (2 * c.fy)) * 180) / Math.PI;
    }
    camera.updateProjectionMatrix();
    controls.update();
  });

  function resize() {
    const w = canvas.clientWidth;
    const h = canvas.clientHeight;
    if (canvas.width !== w || canvas.height !== h) {
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
  }

  applyUi();
  await buildSplats();

  // Frame time: mean interval of the last 60 animation frames.
  const intervals = [];
  let last = performance.now();
  let frames = 0;
  renderer.setAnimationLoop(() => {
    const now = performance.now();
    intervals.push(now - last);
    if (intervals.length > 60) intervals.shift();
    last = now;
    resize();
    controls.update();
    headlight.position.copy(camera.position);
    headlight.target.position.copy(controls.target);
    renderer.render(scene, camera);
    api.stats.frame_ms = intervals.reduce((a, b) => a + b, 0) / intervals.length;
    ui('stats').textContent = `${data.summary}; ${api.stats.frame_ms.toFixed(1)} ms per frame`;
    if (++frames === 5 && !api.error) {
      api.ready = true;
      document.documentElement.dataset.ready = 'true';
      console.log('atlasgs viewer ready');
    }
  });
  api.stats.mesh_triangles = data.mesh ? data.mesh.triangles : 0;
  api.stats.splats = data.splats ? data.splats.count : 0;
}

main().catch(fail);
