// The WebGL view: the server's mesh (rest UVs, indices and surfaces once; deformed positions
// and normals per frame), orbit and zoom, the four render modes, and the session's light and
// material. Colours are used as the server's renderer uses them (no sRGB conversion), so the two
// views can be compared side by side.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

THREE.ColorManagement.enabled = false;

const kFieldOfView = 22; // degrees, as the server's camera
const kFrameInterval = 1000 / 60; // ms
// The session camera's ranges (core/include/mien/model/scene.hpp): elevation stops short of the
// poles; zoom scales what the framing shows.
export const kCameraLimits = { azimuth: 180, elevation: 80, minZoom: 0.25, maxZoom: 4 };
// A drag across the view's height turns the head a quarter turn and a bit (OrbitControls'
// default, a full turn, made a 200-pixel drag turn it about 180°).
const kRotateSpeed = 0.3;
const kFrontView = { azimuth: 0, elevation: 0, zoom: 1 };

// The direct light as the server's renderer computes it (core/src/render/render.cpp), in place of
// three.js's Blinn-Phong: diffuse light that wraps past the terminator by `mienWrap` per colour
// channel ((n·l + w) / (1 + w): skin, red furthest), and the server's plain specular lobe
// pow(n·h, shininess) (three.js normalises its lobe, which made the browser's highlights about
// four times brighter), whose n·h hair replaces by `mienAnisotropy` with Kajiya and Kay's sine of
// the angle between the strand and h. The strand runs along the texture's v: ∂p/∂v, from screen
// derivatives, in view space. Light intensities are π (see the constructor), hence the 1/π.
const kServerDirectLight = `
varying vec3 vViewPosition;
varying vec2 mienUv;
uniform vec3 mienWrap;
uniform float mienAnisotropy;

struct BlinnPhongMaterial {
	vec3 diffuseColor;
	vec3 specularColor;
	float specularShininess;
	float specularStrength;
};

void RE_Direct_BlinnPhong( const in IncidentLight directLight, const in vec3 geometryPosition, const in vec3 geometryNormal, const in vec3 geometryViewDir, const in vec3 geometryClearcoatNormal, const in BlinnPhongMaterial material, inout ReflectedLight reflectedLight ) {
	float facing = dot( geometryNormal, directLight.direction );
	vec3 wrapped = saturate( ( vec3( facing ) + mienWrap ) / ( 1.0 + mienWrap ) ) * directLight.color;
	reflectedLight.directDiffuse += wrapped * BRDF_Lambert( material.diffuseColor );
	vec3 halfDir = normalize( directLight.direction + geometryViewDir );
	float roundLobe = max( dot( geometryNormal, halfDir ), 0.0 );
	vec3 strand = dFdy( -vViewPosition ) * dFdx( mienUv ).x - dFdx( -vViewPosition ) * dFdy( mienUv ).x;
	strand -= geometryNormal * dot( geometryNormal, strand );
	float strandLength = length( strand );
	float strandCos = strandLength > 1e-12 ? dot( strand, halfDir ) / strandLength : 1.0;
	float strandLobe = strandLength > 1e-12 ? sqrt( max( 1.0 - strandCos * strandCos, 0.0 ) ) : roundLobe;
	float lobe = facing > 0.0 ? pow( mix( roundLobe, strandLobe, mienAnisotropy ), material.specularShininess ) : 0.0;
	reflectedLight.directSpecular += directLight.color * RECIPROCAL_PI * material.specularColor * lobe * material.specularStrength;
}

void RE_IndirectDiffuse_BlinnPhong( const in vec3 irradiance, const in vec3 geometryPosition, const in vec3 geometryNormal, const in vec3 geometryViewDir, const in vec3 geometryClearcoatNormal, const in BlinnPhongMaterial material, inout ReflectedLight reflectedLight ) {
	reflectedLight.indirectDiffuse += irradiance * BRDF_Lambert( material.diffuseColor );
}

#define RE_Direct RE_Direct_BlinnPhong
#define RE_IndirectDiffuse RE_IndirectDiffuse_BlinnPhong
`;
function serverShading(material, wrap, anisotropy) {
  material.onBeforeCompile = (shader) => {
    shader.uniforms.mienWrap = { value: new THREE.Vector3(...wrap) };
    shader.uniforms.mienAnisotropy = { value: anisotropy };
    shader.vertexShader = shader.vertexShader
      .replace('#include <common>', '#include <common>\nvarying vec2 mienUv;')
      .replace('#include <uv_vertex>', '#include <uv_vertex>\n\tmienUv = uv;');
    shader.fragmentShader = shader.fragmentShader.replace('#include <lights_phong_pars_fragment>', kServerDirectLight);
  };
  // Materials that shade differently compile to different programs.
  material.customProgramCacheKey = () => `wrap:${wrap.join(',')};anisotropy:${anisotropy}`;
}

// True when WebGL runs on a CPU rasterizer (SwiftShader, llvmpipe: headless browsers, machines
// without a GPU). There 4× MSAA costs more than a whole frame at 30 fps (13 of 34 ms measured
// with SwiftShader on two cores), so the view is drawn without it.
function softwareRenderer() {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return false;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /swiftshader|llvmpipe|softpipe|software/i.test(name);
}

export class Viewport {
  constructor(container) {
    this.container = container;
    this.software = softwareRenderer();
    // preserveDrawingBuffer: the canvas can be read back (tests, screenshots) after a draw.
    this.renderer = new THREE.WebGLRenderer({ antialias: !this.software, preserveDrawingBuffer: true });
    this.renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    container.append(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(kFieldOfView, 1, 1, 1000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = false;
    // The view is the session's camera (azimuth, elevation, zoom about the framing): it orbits
    // and zooms about the framed head and never pans, which the server's camera cannot.
    this.controls.enablePan = false;
    this.controls.rotateSpeed = kRotateSpeed;
    this.controls.minPolarAngle = THREE.MathUtils.degToRad(90 - kCameraLimits.elevation);
    this.controls.maxPolarAngle = THREE.MathUtils.degToRad(90 + kCameraLimits.elevation);
    this.controls.addEventListener('change', () => {
      if (!this.placing && this.center) this.followControls();
      this.draw();
    });
    this.controls.addEventListener('start', () => {
      this.orbiting = true;
      this.viewAtStart = { ...this.view };
    });
    this.controls.addEventListener('end', () => {
      this.orbiting = false;
      // A click that moved nothing is no edit (it would clear the redo history).
      const moved = ['azimuth', 'elevation', 'zoom'].some((k) => this.view[k] !== this.viewAtStart?.[k]);
      if (moved) this.onCameraChange?.(this.view);
    });
    this.view = { ...kFrontView };

    // Light intensities of π undo three.js's 1/π Lambert factor: albedo × N·L as on the server.
    this.light = new THREE.PointLight(0xffffff, Math.PI, 0, 0);
    this.ambient = new THREE.AmbientLight(0xffffff, 0.28 * Math.PI);
    this.scene.add(this.light, this.ambient);

    this.mode = 'smooth';
    this.materials = [];
    this.pending = false;
    new ResizeObserver(() => this.resize()).observe(container);
  }

  // mesh: GET /api/v1/models/{id}/mesh; framings: GET /api/v1/models/{id}'s framings (the rest
  // bounds of the face, the head and the bust).
  setModel(mesh, framings) {
    if (this.mesh) {
      // Another model (a session on an uploaded avatar): the last one's buffers and textures go.
      this.scene.remove(this.mesh);
      this.mesh.geometry.dispose();
      for (const material of this.materials) {
        if (material.userData.texture) material.userData.texture.dispose();
        material.dispose();
      }
    }
    const geometry = new THREE.BufferGeometry();
    this.vertexCount = mesh.vertices;
    geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(mesh.positions), 3));
    geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(mesh.normals), 3));
    geometry.setAttribute('uv', new THREE.BufferAttribute(new Float32Array(mesh.uvs), 2));
    // Per-vertex colours multiply the base colour (glTF COLOR_0: the default head's baked ambient
    // occlusion), as on the server.
    this.hasVertexColors = Array.isArray(mesh.colors);
    if (this.hasVertexColors) geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(mesh.colors), 3));
    geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(mesh.indices), 1));
    this.skinColor = mesh.skin_color;
    this.surfaces = mesh.surfaces;
    const loader = new THREE.TextureLoader();
    this.materials = mesh.surfaces.map((surface, i) => {
      geometry.addGroup(surface.first_index, surface.index_count, i);
      // As the server renders: back faces culled except on the open shells (glTF doubleSided).
      const material = new THREE.MeshPhongMaterial({ side: surface.material.double_sided ? THREE.DoubleSide : THREE.FrontSide });
      serverShading(material, surface.material.wrap ?? [0, 0, 0], surface.material.anisotropy ?? 0);
      if (surface.material.texture) {
        material.userData.texture = loader.load(surface.material.texture, (t) => {
          t.colorSpace = THREE.NoColorSpace;
          this.draw();
        });
        material.userData.texture.flipY = false; // glTF UV convention
      }
      return material;
    });
    this.mesh = new THREE.Mesh(geometry, this.materials);
    this.mesh.frustumCulled = false; // the deformed mesh moves; its rest bounds would be wrong
    this.scene.add(this.mesh);

    this.framings = framings;
    this.framing = null;
    this.frame(this.sceneState?.camera?.framing ?? 'bust');
  }

  // Frames `framing` (face, head or bust) with the session camera's view.
  frame(framing) {
    this.framing = framing;
    const reach = (this.framings[framing] ?? this.framings.bust).reach;
    const min = [0, 1, 2].map((i) => Math.min(...reach.map((p) => p[i])));
    const max = [0, 1, 2].map((i) => Math.max(...reach.map((p) => p[i])));
    this.center = new THREE.Vector3(...min.map((v, i) => (v + max[i]) / 2));
    this.placeCamera(this.view);
  }

  // The server's camera for `view` (core/src/model/camera_fit.cpp, on the reach points GET
  // /models/{id} serves): it looks at the centre of what the framing reaches and stands back until
  // all of it fits the picture's width and height as seen from there, times the framing's margin;
  // zoom divides the gap to the nearest point.
  fitCamera(view) {
    const { reach, margin } = this.framings[this.framing] ?? this.framings.bust;
    const azimuth = THREE.MathUtils.degToRad(view.azimuth);
    const elevation = THREE.MathUtils.degToRad(view.elevation);
    const toward = new THREE.Vector3(Math.sin(azimuth) * Math.cos(elevation), Math.sin(elevation), Math.cos(azimuth) * Math.cos(elevation));
    const side = new THREE.Vector3().crossVectors(toward.clone().negate(), new THREE.Vector3(0, 1, 0)).normalize();
    const up = new THREE.Vector3().crossVectors(side, toward.clone().negate());
    const seen = [0, 0, 0];
    let front = 0;
    const d = new THREE.Vector3();
    for (const p of reach) {
      d.set(p[0] - this.center.x, p[1] - this.center.y, p[2] - this.center.z);
      const q = [d.dot(side), d.dot(up), d.dot(toward)];
      for (let i = 0; i < 3; i++) seen[i] = Math.max(seen[i], Math.abs(q[i]));
      front = Math.max(front, q[2]);
    }
    const aspect = this.camera.aspect;
    const radius = Math.max(seen[1], seen[0] / aspect) * margin;
    const fov = THREE.MathUtils.degToRad(kFieldOfView);
    const fovy = aspect < 1 ? 2 * Math.atan(Math.tan(fov / 2) / aspect) : fov;
    const fullGap = radius / Math.tan(fov / 2); // at zoom 1
    const distance = fullGap / view.zoom + front;
    const depth = Math.max(radius, seen[2]) * 1.2;
    return { toward, front, fullGap, distance, fovy, near: Math.max(distance - depth, (0.5 * fullGap) / view.zoom), far: distance + depth };
  }

  // The session's camera: its framing, azimuth, elevation and zoom.
  setCamera(camera) {
    const view = { ...kFrontView, ...camera };
    const moved = ['azimuth', 'elevation', 'zoom'].some((k) => Math.abs(view[k] - this.view[k]) > 1e-3);
    if (this.framings && (camera.framing ?? 'bust') !== this.framing) {
      this.view = { azimuth: view.azimuth, elevation: view.elevation, zoom: view.zoom };
      this.frame(camera.framing ?? 'bust');
    } else if (moved) {
      this.placeCamera(view);
    }
  }

  // Puts the camera where the session's camera stands: `view` is its azimuth and elevation
  // (degrees) and zoom.
  placeCamera(view) {
    this.view = { azimuth: view.azimuth ?? 0, elevation: view.elevation ?? 0, zoom: view.zoom ?? 1 };
    if (!this.center) return;
    const fit = this.fitCamera(this.view);
    this.fit = fit;
    this.placing = true;
    this.camera.position.copy(this.center).addScaledVector(fit.toward, fit.distance);
    this.camera.fov = THREE.MathUtils.radToDeg(fit.fovy);
    this.camera.near = fit.near;
    this.camera.far = fit.far;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(this.center);
    this.controls.update();
    this.placing = false;
    this.draw();
  }

  // The orbit or the wheel moved the camera: the session camera's view from its direction and
  // distance (azimuth and elevation in tenths of a degree, zoom in hundredths, within range),
  // and the camera put where that view's fit puts it, as on the server.
  followControls() {
    const offset = this.camera.position.clone().sub(this.center);
    const distance = offset.length();
    const round = (v, step) => Math.round(v / step) * step;
    const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));
    const azimuth = THREE.MathUtils.radToDeg(Math.atan2(offset.x, offset.z));
    const elevation = THREE.MathUtils.radToDeg(Math.asin(clamp(offset.y / distance, -1, 1)));
    const zoom = this.fit.fullGap / Math.max(distance - this.fit.front, 1e-6);
    this.placeCamera({
      azimuth: clamp(round(azimuth, 0.1), -kCameraLimits.azimuth, kCameraLimits.azimuth),
      elevation: clamp(round(elevation, 0.1), -kCameraLimits.elevation, kCameraLimits.elevation),
      zoom: clamp(round(zoom, 0.01), kCameraLimits.minZoom, kCameraLimits.maxZoom),
    });
  }

  // buffer: f32 positions then normals (GET …/mesh?format=f32, or one frame of …/clip).
  setVertices(buffer, frame = 0) {
    const n = this.vertexCount * 3;
    const floats = new Float32Array(buffer, frame * n * 8, n * 2);
    const geometry = this.mesh.geometry;
    geometry.attributes.position.array.set(floats.subarray(0, n));
    geometry.attributes.normal.array.set(floats.subarray(n, 2 * n));
    geometry.attributes.position.needsUpdate = true;
    geometry.attributes.normal.needsUpdate = true;
    this.draw();
  }

  // The light alone (a frame's sampled light during playback): no material changes.
  setLight(position, color) {
    this.light.position.set(...position);
    this.light.color.setRGB(...color);
    this.draw();
  }

  setMode(mode) {
    this.mode = mode;
    this.applyMaterials();
  }

  // scene: the session's scene (light, material, background).
  setScene(scene) {
    this.sceneState = scene;
    // A drag in progress is not undone by an answer to the one before it.
    if (!this.orbiting) this.setCamera(scene.camera ?? {});
    const [x, y, z] = scene.light.position;
    this.light.position.set(x, y, z);
    this.light.color.setRGB(...scene.light.color);
    this.ambient.intensity = scene.light.ambient * Math.PI;
    this.renderer.setClearColor(new THREE.Color(...scene.background), 1);
    this.mode = scene.mode;
    this.applyMaterials();
  }

  applyMaterials() {
    if (!this.surfaces || !this.sceneState) return;
    const s = this.sceneState;
    this.surfaces.forEach((surface, i) => {
      const m = this.materials[i];
      const base = surface.material.color;
      // A skin-tinted surface takes the scene's diffuse colour relative to the skin colour.
      const tint = surface.material.skin_tinted
        ? s.material.diffuse.map((d, c) => d / Math.max(this.skinColor[c], 1e-3))
        : [1, 1, 1];
      const textured = this.mode === 'textured' && m.userData.texture;
      m.map = textured ? m.userData.texture : null;
      const albedo = textured ? tint : base.map((b, c) => b * tint[c]);
      m.color.setRGB(...albedo);
      m.specular.setRGB(...s.material.specular.map((v) => v * surface.material.specular));
      m.shininess = s.material.shininess * (surface.material.gloss ?? 1); // the eyes are wet: a sharper highlight
      m.flatShading = this.mode === 'flat' || this.mode === 'wireframe';
      m.wireframe = this.mode === 'wireframe';
      m.vertexColors = this.hasVertexColors && this.mode !== 'wireframe'; // the server's lines are the plain colour
      m.needsUpdate = true;
    });
    this.draw();
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.container;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, true);
    this.camera.aspect = w / h;
    this.placeCamera(this.view); // the fit depends on the picture's shape, as the server's does
  }

  // Draws once the current task's changes are made (a microtask) when nothing was drawn during
  // the last frame interval, otherwise on the next animation frame; either way, several changes
  // draw once. Drawing without waiting for the next frame, as the three.js editor does, shows an
  // edit up to a frame sooner.
  draw() {
    if (this.pending) return;
    this.pending = true;
    const draw = (now) => {
      this.pending = false;
      this.render(now);
    };
    if (performance.now() - (this.lastDraw ?? -Infinity) >= kFrameInterval) {
      queueMicrotask(() => draw(performance.now()));
    } else {
      requestAnimationFrame(draw);
    }
  }

  render(now) {
    this.lastDraw = now;
    if (this.mesh) this.renderer.render(this.scene, this.camera);
    const waiting = this.waiting || [];
    this.waiting = [];
    waiting.forEach((resolve) => resolve());
  }

  // Resolves once the pending draw has been rendered.
  drawn() {
    if (!this.pending) return Promise.resolve();
    return new Promise((resolve) => (this.waiting = [...(this.waiting || []), resolve]));
  }
}
