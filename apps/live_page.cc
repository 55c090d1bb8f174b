// The page of the live view (apps/live_view.h): three.js from /three/, the mesh frames from
// /frame (long poll), camera images from /camera/C.jpg, and the displayed frame's latency posted
// back to /shown. The status line carries data-frame / data-shown attributes for tests.
#include "apps/live_view.h"

namespace meshsteer {

const std::string& LiveViewPage() {
  static const std::string page = R"PAGE(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>meshsteer live</title>
<style>
 body { margin: 0; background: #1d1f21; color: #e0e0e0; font: 14px sans-serif; overflow: hidden; }
 #status { position: absolute; left: 0; top: 0; right: 0; padding: 6px 10px; background: #000a; }
 #view { position: absolute; left: 0; top: 30px; bottom: 0; right: 340px; }
 #cams { position: absolute; top: 30px; right: 0; width: 340px; bottom: 0; overflow-y: auto; }
 #cams figure { margin: 4px; } #cams img { width: 330px; background: #333; display: block; }
 #cams figcaption { font-size: 12px; color: #aaa; }
</style>
<script type="importmap">{"imports": {"three": "/three/three.module.js"}}</script>
</head><body>
<div id="status" data-frame="-1" data-shown="0">meshsteer live: connecting...</div>
<div id="view"></div><div id="cams"></div>
<script>
 window.addEventListener('error', e => {
   document.getElementById('status').textContent = 'meshsteer live: page error: ' + e.message; });
 window.addEventListener('unhandledrejection', e => {
   document.getElementById('status').textContent = 'meshsteer live: page error: ' + e.reason; });
</script>
<script type="module">
const status = document.getElementById('status');
let THREE;
try { THREE = await import('three'); } catch (e) {
  status.textContent = 'three.js not found: start meshsteer live with --three DIR ' +
      '(the build/ folder of the three npm package, installed by .ci/setup)';
  throw e;
}
const info = await (await fetch('/mesh')).json();
const n = info.vertices;
const view = document.getElementById('view');
// ?scale=S renders at S x the page's pixels (default 1; software WebGL, as in headless Chromium
// without a GPU, keeps up better at 0.5).
const scale = Number(new URLSearchParams(location.search).get('scale') || 1);
const renderer = new THREE.WebGLRenderer({ antialias: scale >= 1 });
renderer.setPixelRatio(Math.min(2, Math.max(0.25, scale)) * (window.devicePixelRatio || 1));
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x30343a);
const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 1000);
const up = new THREE.Vector3(...info.up);
camera.up.copy(up);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
scene.add(sun);
const geometry = new THREE.BufferGeometry();
const positions = new Float32Array(n * 3);
geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
geometry.setIndex(info.triangles);
const mesh = new THREE.Mesh(geometry, new THREE.MeshStandardMaterial(
    { color: 0xc89a6a, roughness: 0.8, side: THREE.DoubleSide }));
mesh.visible = false;
scene.add(mesh);
const grid = new THREE.GridHelper(10, 20, 0x777777, 0x4a4a4a);
grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), up);
scene.add(grid);
function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h, false);
  renderer.domElement.style.width = w + 'px'; renderer.domElement.style.height = h + 'px';
  camera.aspect = w / Math.max(1, h); camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize); resize();

// Camera images with detections, refreshed while shown.
info.cameras.forEach((name, c) => {
  const fig = document.createElement('figure');
  const img = document.createElement('img');
  const cap = document.createElement('figcaption'); cap.textContent = name;
  fig.appendChild(img); fig.appendChild(cap); document.getElementById('cams').appendChild(fig);
  const reload = () => { img.src = '/camera/' + c + '.jpg?t=' + Date.now(); };
  img.dataset.loads = 0;
  img.onload = () => { img.dataset.loads = Number(img.dataset.loads) + 1; setTimeout(reload, 200); };
  img.onerror = () => setTimeout(reload, 500);
  reload();
});

let last = -1, arrival = 0, meshLatency = 0, fresh = false, shown = 0, target = null;
const times = [];
async function poll() {
  for (;;) {
    try {
      const r = await fetch('/frame?after=' + last, { cache: 'no-store' });
      if (r.status === 200) {
        const buf = await r.arrayBuffer();
        if (buf.byteLength === n * 12) {
          positions.set(new Float32Array(buf));
          last = Number(r.headers.get('X-Frame'));
          arrival = Number(r.headers.get('X-Arrival-Ms'));
          meshLatency = Number(r.headers.get('X-Latency-Ms'));
          fresh = true;
        }
      }
    } catch (e) {
      status.textContent = 'meshsteer live: the server stopped (frame ' + last + ')';
      await new Promise(ok => setTimeout(ok, 1000));
    }
  }
}
poll();

function frame() {
  requestAnimationFrame(frame);
  if (!fresh) return;
  fresh = false;
  geometry.attributes.position.needsUpdate = true;
  geometry.computeVertexNormals();
  geometry.computeBoundingSphere();
  mesh.visible = true;
  const s = geometry.boundingSphere;
  if (!target) target = s.center.clone(); else target.lerp(s.center, 0.2);
  const side = new THREE.Vector3(1, 0.3, 1);
  side.addScaledVector(up, -side.dot(up)).normalize();
  camera.position.copy(target).addScaledVector(side, 3.2 * s.radius).addScaledVector(up, 0.8 * s.radius);
  camera.lookAt(target);
  sun.position.copy(camera.position).addScaledVector(up, 2 * s.radius);
  renderer.render(scene, camera);
  const now = Date.now();
  const latency = now - arrival;
  ++shown;
  times.push(now); while (times.length > 30) times.shift();
  const fps = times.length > 1 ? 1000 * (times.length - 1) / (times[times.length - 1] - times[0]) : 0;
  status.dataset.frame = String(last); status.dataset.shown = String(shown);
  status.textContent = info.title + ' | frame ' + last + ' | shown ' + fps.toFixed(1) +
      ' frames/s | latency frame \u2192 mesh ' + meshLatency.toFixed(1) + ' ms, frame \u2192 screen ' +
      latency.toFixed(1) + ' ms';
  fetch('/shown?frame=' + last + '&latency_ms=' + latency.toFixed(2), { method: 'POST' }).catch(() => {});
}
requestAnimationFrame(frame);
</script></body></html>
)PAGE";
  return page;
}

}  // namespace meshsteer
