// The usual alternative for server-side frames: three.js in headless Chromium (SwiftShader
// WebGL, as a GPU-less server has), drawing the same head (the server's rest mesh) at
// 512×512 with 4× MSAA and encoding a PNG per frame with canvas.toBlob, timed in the page.
// Prints ms per frame, to compare with frames.mjs's frame.png over fresh connections.
//   node bench/http/threejs_frame.mjs [FRAMES]   (tests/node_modules has playwright-core)
import { createRequire } from 'node:module';
import { startServer } from './lib.mjs';

const require = createRequire(new URL('../../tests/package.json', import.meta.url));
const { chromium } = require('playwright-core');
const frames = Number(process.argv[2] || 60);
const server = await startServer(process.env.MIEN_BIN || 'build/bin/mien', ['--web', 'web']);
const browser = await chromium.launch({
  executablePath: process.env.MIEN_CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
try {
  const page = await browser.newPage();
  await page.goto(`${server.base}/index.html`);
  const result = await page.evaluate(async (count) => {
    const THREE = await import('/node_modules/three/build/three.module.js');
    const mesh = await (await fetch('/api/v1/model/mesh')).json();
    const canvas = document.createElement('canvas');
    canvas.width = canvas.height = 512;
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setSize(512, 512, false);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(mesh.positions, 3));
    geometry.setAttribute('normal', new THREE.Float32BufferAttribute(mesh.normals, 3));
    geometry.setIndex(mesh.indices);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0.16, 0.17, 0.19);
    scene.add(new THREE.Mesh(geometry, new THREE.MeshPhongMaterial({ color: 0xdea88c, shininess: 24 })));
    const light = new THREE.PointLight(0xffffff, 1, 0, 0);
    light.position.set(25, 30, 70);
    scene.add(light, new THREE.AmbientLight(0xffffff, 0.28));
    const camera = new THREE.PerspectiveCamera(30, 1, 1, 500);
    camera.position.set(0, 0, 60);
    const times = [];
    let bytes = 0;
    for (let i = 0; i < count; ++i) {
      const started = performance.now();
      scene.children[0].rotation.y = i * 0.01;  // a new frame each time
      renderer.render(scene, camera);
      const blob = await new Promise((resolve) => canvas.toBlob(resolve, 'image/png'));
      bytes = blob.size;
      times.push(performance.now() - started);
    }
    times.sort((a, b) => a - b);
    return { p50: times[Math.floor(times.length / 2)], p95: times[Math.floor(times.length * 0.95)], bytes };
  }, frames);
  console.log(`three.js in headless Chromium, 512x512 PNG per frame (${frames} frames): p50 ${result.p50.toFixed(2)} ms, ` +
              `p95 ${result.p95.toFixed(2)} ms, ${result.bytes} bytes`);
} finally {
  await browser.close();
  server.stop();
}
