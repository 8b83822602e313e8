// Checking a glb with others' code, for the e2e tests: the Khronos glTF-Validator, and three.js
// (the editor's pinned GLTFLoader, AnimationMixer and CPU skinning) playing it in the page.
import assert from 'node:assert/strict';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');

// No errors and no warnings.
export async function validate(bytes) {
  const report = await validator.validateBytes(new Uint8Array(bytes), { uri: 'export.glb', maxIssues: 100 });
  const listed = report.issues.messages.map((m) => `${m.code} ${m.pointer ?? ''}: ${m.message}`).join('\n');
  assert.equal(report.issues.numErrors, 0, `validator errors:\n${listed}`);
  assert.equal(report.issues.numWarnings, 0, `validator warnings:\n${listed}`);
  return report;
}

// three.js plays the glb at each frame's time; every primitive's vertices, skinned and morphed on
// the CPU (SkinnedMesh.getVertexPosition), in the file's order: the model's vertex order.
export async function threePositions(page, bytes, times) {
  return page.evaluate(
    async ({ data, times }) => {
      const THREE = await import('three');
      const { GLTFLoader } = await import('three/addons/loaders/GLTFLoader.js');
      const buffer = Uint8Array.from(atob(data), (c) => c.charCodeAt(0)).buffer;
      const gltf = await new GLTFLoader().parseAsync(buffer, '');
      const meshes = [];
      gltf.scene.traverse((o) => o.isSkinnedMesh && meshes.push(o));
      const mixer = new THREE.AnimationMixer(gltf.scene);
      if (gltf.animations.length) {
        // Once and held at its end, so the last frame is the last pose (not the first again).
        const action = mixer.clipAction(gltf.animations[0]);
        action.setLoop(THREE.LoopOnce);
        action.clampWhenFinished = true;
        action.play();
      }
      const out = [];
      const v = new THREE.Vector3();
      for (const t of times) {
        mixer.setTime(t);
        gltf.scene.updateMatrixWorld(true);
        const positions = [];
        for (const mesh of meshes) {
          const count = mesh.geometry.attributes.position.count;
          for (let i = 0; i < count; i++) {
            mesh.getVertexPosition(i, v);
            v.applyMatrix4(mesh.matrixWorld);
            positions.push(v.x, v.y, v.z);
          }
        }
        out.push(positions);
      }
      return {
        positions: out,
        primitives: meshes.length,
        morphs: meshes[0].morphTargetInfluences.length,
        names: Object.keys(meshes[0].morphTargetDictionary),
        duration: gltf.animations[0]?.duration ?? 0,
        tracks:
          gltf.animations[0]?.tracks.map((t) => {
            const kind = t.createInterpolant.isInterpolantFactoryMethodGLTFCubicSpline
              ? 'CUBICSPLINE'
              : { 2300: 'STEP', 2301: 'LINEAR' }[t.getInterpolation()];
            return `${t.name} ${kind}`;
          }) ?? [],
      };
    },
    { data: Buffer.from(bytes).toString('base64'), times },
  );
}

// The largest distance between the same vertex in two position lists.
export function worstError(a, b) {
  let worst = 0;
  for (let i = 0; i < a.length; i += 3)
    worst = Math.max(worst, Math.hypot(a[i] - b[i], a[i + 1] - b[i + 1], a[i + 2] - b[i + 2]));
  return worst;
}
