// Loads a GLB in three.js (GLTFLoader) inside headless Chromium, plays its animation clip with an
// AnimationMixer and renders it at the given times. Prints one JSON line: the target names three.js
// read, the morph influences of every morphed mesh at each time, and the share of pixels that
// differ between the first two renders, and the world rotation of the joints `head`, `eye_l` and
// `eye_r` (x, y, z, w; null where absent) at each time. With OUT_DIR set, saves each render as a PNG there.
//   node three.mjs face.glb T1 T2 [...]
import { writeFile } from 'node:fs/promises';
import path from 'node:path';
import { launchChromium, serve } from './browser.mjs';

const [glb, ...timeArgs] = process.argv.slice(2);
const times = timeArgs.map(Number);
const outDir = process.env.OUT_DIR;

const page = `<!doctype html><html><body style="margin:0">
<script type="importmap">{"imports":{"three":"/three/build/three.module.js","three/addons/":"/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
window.run = async (times) => {
  const gltf = await new GLTFLoader().loadAsync('/face.glb');
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x202428);
  scene.add(gltf.scene);
  // facefactor's lights (shaders/face.wgsl), in three.js's units (a light of intensity π lights a
  // white Lambertian surface facing it to 1): its sky over a warm bounce, its warm key from the
  // upper left (the head's +x), its cool fill from the right.
  const linear = (r, g, b) => new THREE.Color().setRGB(r, g, b, THREE.LinearSRGBColorSpace);
  scene.add(new THREE.HemisphereLight(linear(0.30, 0.32, 0.38), linear(0.16, 0.12, 0.11), Math.PI));
  const key = new THREE.DirectionalLight(linear(1.0, 0.94, 0.86), 1.05 * Math.PI);
  key.position.set(-0.45, 0.55, 0.70);
  scene.add(key);
  const fill = new THREE.DirectionalLight(linear(0.50, 0.58, 0.72), 0.35 * Math.PI);
  fill.position.set(0.70, 0.05, 0.55);
  scene.add(fill);
  // facefactor's close-up, as the GLB carries it; a GLB without one is framed by its box.
  let camera = gltf.cameras.find((c) => c.name === 'camera_face');
  if (camera) {
    gltf.scene.updateMatrixWorld(true);
    camera.aspect = 1;
    camera.updateProjectionMatrix();
  } else {
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const centre = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    camera = new THREE.PerspectiveCamera(30, 1, size.length() / 100, size.length() * 10);
    camera.position.set(centre.x, centre.y, centre.z + 2.2 * Math.max(size.x, size.y));
    camera.lookAt(centre);
  }
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setSize(400, 400);
  document.body.appendChild(renderer.domElement);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(gltf.animations[0]).play();
  const morphed = [];
  gltf.scene.traverse((o) => { if (o.morphTargetInfluences) morphed.push(o); });
  const gl = renderer.getContext();
  const frames = [];
  for (const t of times) {
    mixer.setTime(t);
    renderer.render(scene, camera);
    const pixels = new Uint8Array(400 * 400 * 4);
    gl.readPixels(0, 0, 400, 400, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    const joints = ['head', 'eye_l', 'eye_r'].map((name) => {
      const joint = gltf.scene.getObjectByName(name);
      return joint ? joint.getWorldQuaternion(new THREE.Quaternion()).toArray() : null;
    });
    frames.push({ t, influences: morphed.map((m) => Array.from(m.morphTargetInfluences)), joints, pixels, png: renderer.domElement.toDataURL('image/png') });
  }
  let differ = 0;
  if (frames.length >= 2) {
    const [a, b] = [frames[0].pixels, frames[1].pixels];
    for (let i = 0; i < a.length; i += 4) {
      if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 12) differ++;
    }
  }
  return {
    clip: { name: gltf.animations[0].name, duration: gltf.animations[0].duration },
    meshes: morphed.length,
    targetNames: Object.keys(morphed[0].morphTargetDictionary),
    frames: frames.map(({ t, influences, joints, png }) => ({ t, influences, joints, png })),
    differ: differ / (400 * 400),
  };
};
window.ready = true;
</script></body></html>`;

const server = await serve((url) => {
  if (url === '/') return { page };
  if (url === '/face.glb') return glb;
  throw new Error('not found');
});
const browser = await launchChromium(['--disable-gpu-sandbox']);
try {
  const tab = await browser.newPage();
  const errors = [];
  tab.on('pageerror', (e) => errors.push(String(e)));
  tab.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await tab.goto(`http://127.0.0.1:${server.address().port}/`);
  await tab.waitForFunction('window.ready === true', { timeout: 30000 });
  const result = await tab.evaluate((t) => window.run(t), times);
  if (outDir) {
    for (const f of result.frames) {
      await writeFile(path.join(outDir, `three-${f.t.toFixed(3)}.png`), Buffer.from(f.png.split(',')[1], 'base64'));
    }
  }
  for (const f of result.frames) delete f.png;
  console.log(JSON.stringify({ ...result, errors }));
} finally {
  await browser.close();
  server.close();
}
