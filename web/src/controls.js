// The controls (lil-gui): parameter sliders, expressions and blends, light and material, the
// animation's settings; shown from the session's state.
import GUI from 'lil-gui';
import { editCamera, editParameter, editScene, endGesture, showCamera } from './editing.js';
import { updateCounter, updateKeyButtons } from './keyframes.js';
import { guarded, message } from './messages.js';
import { makeAccessible } from './sliders.js';
import { scheduleCurves } from './plotting.js';
import { mutate, refreshState } from './session.js';
import { $, animated, keyFrames, state, timeline, viewLength, viewport } from './state.js';

const kInterpolations = ['step', 'linear', 'bspline', 'cardinal', 'cardinal-hold', 'monotone'];
const kGroups = [
  ['head', 'Head'],
  ['eyes', 'Eyes'],
  ['mouth', 'Mouth'],
];

// ---- controls (lil-gui) -------------------------------------------------------------------------
const gui = new GUI({ container: $('controls'), title: 'Face', width: 300 });
export const ui = {
  parameters: {}, // name → controller
  values: {},
  scene: {
    camera: { azimuth: 0, elevation: 0, zoom: 1 },
    light: { x: 0, y: 0, z: 0, color: [1, 1, 1], ambient: 0.3 },
    material: { diffuse: [1, 1, 1], specular: [1, 1, 1], shininess: 20 },
    background: [0, 0, 0],
  },
  animation: { fps: 25, interpolation: 'cardinal-hold', tension: 0.5, framesBetween: 10 },
  idle: { enabled: false, seed: 0, amount: 1 },
  override: { parameter: 'jawangle', interpolation: '(default)' },
  blend: {},
  newExpression: { name: 'my-expression' },
};

export function buildControls() {
  const model = state.model;
  for (const [group, title] of kGroups) {
    const folder = gui.addFolder(title);
    for (const p of model.parameters.filter((q) => q.group === group)) {
      ui.values[p.name] = p.default;
      const range = p.max - p.min;
      const c = folder
        .add(ui.values, p.name, p.min, p.max, range > 10 ? 0.5 : 0.01)
        .decimals(range > 10 ? 1 : 2)
        .name(p.label)
        .onChange((v) => editParameter(p.name, v))
        .onFinishChange(() => endGesture());
      c.domElement.title = `${p.name}: ${p.description}${p.unit ? ` (${p.unit})` : ''}`;
      c.domElement.dataset.parameter = p.name;
      makeAccessible(c, { unit: p.unit });
      ui.parameters[p.name] = c;
    }
  }
  // Parameters in groups the GUI does not name still get sliders.
  const others = model.parameters.filter((p) => !kGroups.some(([g]) => g === p.group));
  if (others.length) {
    const folder = gui.addFolder('Other');
    for (const p of others) {
      ui.values[p.name] = p.default;
      ui.parameters[p.name] = folder
        .add(ui.values, p.name, p.min, p.max)
        .name(p.label)
        .onChange((v) => editParameter(p.name, v))
        .onFinishChange(() => endGesture());
    }
  }

  state.expressionFolder = gui.addFolder('Expressions');
  state.blendFolder = gui.addFolder('Blend').close();
  buildExpressionControls();

  // The orbit and the wheel set these too; by keyboard they are the way to turn the camera.
  const camera = gui.addFolder('Camera').close();
  const cameraControl = (key, name, min, max, step) =>
    camera
      .add(ui.scene.camera, key, min, max, step)
      .decimals(step < 1 ? 2 : 0)
      .name(name)
      .onChange(() => editCamera({ ...ui.scene.camera }))
      .onFinishChange(endGesture);
  cameraControl('azimuth', 'azimuth °', -180, 180, 1).domElement.dataset.scene = 'camera-azimuth';
  cameraControl('elevation', 'elevation °', -80, 80, 1).domElement.dataset.scene = 'camera-elevation';
  cameraControl('zoom', 'zoom', 0.25, 4, 0.05).domElement.dataset.scene = 'camera-zoom';
  state.cameraFolder = camera;

  const light = gui.addFolder('Light');
  const material = gui.addFolder('Material');
  const sceneControl = (folder, object, key, name, ...range) => {
    const c = range.length
      ? folder.add(object, key, ...range).decimals(range[2] < 1 ? 2 : 0)
      : folder.addColor(object, key, 1);
    c.name(name).onChange(() => editScene()).onFinishChange(endGesture);
    c.domElement.dataset.scene = `${folder === light ? 'light' : 'material'}-${key}`;
    return c;
  };
  sceneControl(light, ui.scene.light, 'x', 'position x', -100, 100, 1);
  sceneControl(light, ui.scene.light, 'y', 'position y', -100, 100, 1);
  sceneControl(light, ui.scene.light, 'z', 'position z', -100, 100, 1);
  sceneControl(light, ui.scene.light, 'color', 'colour');
  sceneControl(light, ui.scene.light, 'ambient', 'ambient', 0, 1, 0.01);
  sceneControl(material, ui.scene.material, 'diffuse', 'diffuse');
  sceneControl(material, ui.scene.material, 'specular', 'specular');
  sceneControl(material, ui.scene.material, 'shininess', 'shininess', 1, 128, 1);
  sceneControl(material, ui.scene, 'background', 'background');
  state.sceneFolders = [light, material];

  const animation = gui.addFolder('Animation');
  const animationChanged = guarded('Changing the animation', async () => {
    const { fps, interpolation, tension } = ui.animation;
    await mutate('PATCH', '/animation', { fps, interpolation, tension });
    await refreshState();
  });
  const tag = (c, name) => {
    c.domElement.dataset.setting = name;
    return c;
  };
  tag(animation.add(ui.animation, 'fps', 1, 120, 1), 'fps').onFinishChange(animationChanged);
  tag(animation.add(ui.animation, 'interpolation', kInterpolations), 'interpolation').onChange(animationChanged);
  tag(animation.add(ui.animation, 'tension', 0, 1, 0.01).decimals(2), 'tension').onFinishChange(animationChanged);
  tag(animation.add(ui.animation, 'framesBetween', 1, 200, 1), 'frames-between')
    .name('frames between keys')
    .onChange((v) => {
      state.framesBetween = v;
      timeline.set(keyFrames(), state.frame, viewLength());
      scheduleCurves();
    });
  // Idle life: blinks, glances, a slight drift of the head and breathing (docs/animation.md).
  const idleChanged = guarded('Changing idle life', async () => {
    const { enabled, seed, amount } = ui.idle;
    await mutate('PATCH', '/animation', { idle: { enabled, seed: Math.round(seed), amount } });
    await refreshState();
  });
  tag(animation.add(ui.idle, 'enabled'), 'idle').name('idle life').onChange(idleChanged);
  tag(animation.add(ui.idle, 'seed', 0, 9999, 1), 'idle-seed').name('idle seed').onFinishChange(idleChanged);
  tag(animation.add(ui.idle, 'amount', 0, 2, 0.05).decimals(2), 'idle-amount')
    .name('idle amount')
    .onFinishChange(idleChanged);
  const names = model.parameters.map((p) => p.name).concat(['light']);
  tag(animation.add(ui.override, 'parameter', names), 'override-parameter')
    .name('override for')
    .onChange(() => showOverride());
  tag(animation.add(ui.override, 'interpolation', ['(default)', ...kInterpolations]), 'override-interpolation')
    .name('its interpolation')
    .onChange(
      guarded('Changing the override', async (kind) => {
        const tracks = { ...state.session.animation.tracks };
        if (kind === '(default)') delete tracks[ui.override.parameter];
        else tracks[ui.override.parameter] = { ...(tracks[ui.override.parameter] || {}), interpolation: kind };
        await mutate('PATCH', '/animation', { tracks });
        await refreshState();
      }),
    );
  state.animationFolder = animation;
  for (const c of gui.controllersRecursive()) makeAccessible(c);
}

function buildExpressionControls() {
  const folder = state.expressionFolder;
  [...folder.controllers].forEach((c) => c.destroy());
  const apply = (name) =>
    guarded(`Applying ${name}`, async () => {
      state.live = true;
      await mutate('POST', '/expression', { name });
      await refreshState();
    });
  const actions = {};
  for (const e of state.presets) {
    actions[e.name] = apply(e.name);
    const c = folder.add(actions, e.name);
    c.domElement.title = e.description || '';
    c.domElement.dataset.expression = e.name;
  }
  for (const name of Object.keys(state.session ? state.session.expressions : {})) {
    actions[name] = apply(name);
    const c = folder.add(actions, name).name(`${name} (yours)`);
    c.domElement.dataset.expression = name;
  }
  folder.add(ui.newExpression, 'name').name('new name');
  actions.save = guarded('Saving the expression', async () => {
    const name = ui.newExpression.name.trim();
    await mutate('PUT', `/expressions/${encodeURIComponent(name)}`);
    await refreshState();
    message(`Saved the current face as “${name}”.`, 'info');
  });
  folder.add(actions, 'save').name('Save current as expression');

  const blend = state.blendFolder;
  [...blend.controllers].forEach((c) => c.destroy());
  const all = state.presets.map((e) => e.name).concat(Object.keys(state.session ? state.session.expressions : {}));
  for (const name of all) {
    if (!(name in ui.blend)) ui.blend[name] = 0;
    const weight = blend.add(ui.blend, name, 0, 1, 0.05);
    weight.domElement.dataset.blend = name;
    makeAccessible(weight);
  }
  actions.applyBlend = guarded('Blending', async () => {
    const weights = Object.fromEntries(Object.entries(ui.blend).filter(([n, w]) => w > 0 && all.includes(n)));
    if (Object.keys(weights).length === 0) throw new Error('give at least one expression a weight above 0');
    state.live = true;
    await mutate('POST', '/expression', { blend: weights });
    await refreshState();
  });
  blend.add(actions, 'applyBlend').name('Apply blend');
}

function showOverride() {
  const track = state.session.animation.tracks[ui.override.parameter];
  ui.override.interpolation = track && track.interpolation ? track.interpolation : '(default)';
  state.animationFolder.controllers.forEach((c) => c.updateDisplay());
}

// Shows the session's state in every control (without firing their change handlers).
export function applyState({ keepSliders = false } = {}) {
  const s = state.session;
  if (!keepSliders && (state.live || !animated())) setSliders(s.parameters);
  const l = s.scene.light;
  Object.assign(ui.scene.light, { x: l.position[0], y: l.position[1], z: l.position[2], ambient: l.ambient });
  ui.scene.light.color = [...l.color];
  ui.scene.material.diffuse = [...s.scene.material.diffuse];
  ui.scene.material.specular = [...s.scene.material.specular];
  ui.scene.material.shininess = s.scene.material.shininess;
  ui.scene.background = [...s.scene.background];
  for (const f of state.sceneFolders) f.controllersRecursive().forEach((c) => c.updateDisplay());
  $('mode').value = s.scene.mode;
  $('framing').value = s.scene.camera.framing ?? 'bust';
  showCamera(s.scene.camera);
  viewport.setScene(s.scene);
  Object.assign(ui.animation, {
    fps: s.animation.fps,
    interpolation: s.animation.interpolation,
    tension: s.animation.tension,
  });
  Object.assign(ui.idle, s.animation.idle || { enabled: false, seed: 0, amount: 1 });
  showOverride();
  const customNames = Object.keys(s.expressions).join(',');
  if (customNames !== state.customNames) {
    state.customNames = customNames;
    buildExpressionControls();
  }
  timeline.set(keyFrames(), state.frame, viewLength());
  updateKeyButtons();
  updateCounter();
  scheduleCurves();
}

export function setSliders(values) {
  state.shown = { ...values };
  for (const [name, c] of Object.entries(ui.parameters)) {
    if (!(name in values)) continue;
    ui.values[name] = values[name];
    c.updateDisplay();
  }
}
