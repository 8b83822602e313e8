// The editor: wires the server's session to the controls, the WebGL view, the timeline and the
// curve panel. Every value shown comes from the server; the browser does no face math.
import GUI from 'lil-gui';
import { Api, ApiError, openEvents } from './api.js';
import { CurvePanel, kCurveColors } from './curves.js';
import { fileActions } from './files.js';
import { guarded, message, showError } from './messages.js';
import { ModelPicker } from './models.js';
import { SoundTrack } from './sound.js';
import { SpeechPanel } from './speech.js';
import { Timeline } from './timeline.js';
import { Viewport } from './viewport.js';

const kStorageKey = 'mien.session';
const kInterpolations = ['step', 'linear', 'bspline', 'cardinal', 'cardinal-hold', 'monotone'];
const kGroups = [
  ['head', 'Head'],
  ['eyes', 'Eyes'],
  ['mouth', 'Mouth'],
];
const kClipChunk = 300; // frames per /clip request while prefetching for playback

const $ = (id) => document.getElementById(id);
const api = new Api();

// ---- state ------------------------------------------------------------------------------------
const state = {
  model: null, // GET /model: the parameters, which every model shares
  modelId: null, // the model the view shows (the session's)
  presets: [],
  session: null, // the whole session state from the server
  revision: 0,
  frame: 0, // the playhead
  live: true, // true: the view shows the current parameters; false: the animation at `frame`
  shown: {}, // the parameter values on the sliders
  framesBetween: 10,
  playing: false,
  clip: null, // {revision, frames, buffers: [ArrayBuffer per chunk]}
  plotted: new Set(['jawangle']),
  gesture: null,
  gestures: 0,
  meshRevision: 0, // the session revision the view shows
  editAt: null, // when the oldest slider edit not yet sent was made
  appliedEditAt: null, // … and the oldest one the server has but the view does not show yet
};

// Measurements the e2e tests read (window.mien.stats): slider edit → redrawn face, in ms, and
// frames skipped during playback.
// During playback with sound, `sync` holds [shown frame, the audio's frame] pairs.
const stats = { editLatencies: [], playback: { shown: 0, dropped: 0, gaps: [] }, sync: [] };
const sound = new SoundTrack();
window.mien = { stats, sound };
const debug = window.mien;

const viewport = new Viewport($('webgl-view'));
debug.viewport = viewport; // for the console and the benchmarks
const curves = new CurvePanel($('curve-plot'));
const timeline = new Timeline($('timeline'), {
  onScrub: (f) => goToFrame(f),
  onSelect: () => updateKeyButtons(),
  onMoveKey: guarded('Moving the key frame', async (from, to) => {
    await mutate('PUT', `/keyframes/${from}`, { frame: to });
    await refreshState();
  }),
  onDeleteKey: guarded('Deleting the key frame', (f) => deleteKey(f)),
});

const keyFrames = () => state.session.animation.keyframes.map((k) => k.frame);
const speechClips = () => (state.session ? state.session.animation.speech || [] : []);
const speechEnd = () => Math.max(0, ...speechClips().map((c) => c.start + c.duration * state.session.animation.fps));
// The animation's last frame: its last key or the end of its last speech clip.
// Idle life alone runs 10 seconds, as the server's Animation::last_frame() says (kIdleOnlySeconds).
const kIdleOnlySeconds = 10;
const idleOn = () => Boolean(state.session && state.session.animation.idle && state.session.animation.idle.enabled);
const lastKey = () => {
  const end = Math.max(0, ...keyFrames(), speechEnd());
  return Math.ceil(end <= 0 && idleOn() ? kIdleOnlySeconds * state.session.animation.fps : end);
};
const animated = () =>
  state.session && (state.session.animation.keyframes.length > 0 || speechClips().length > 0 || idleOn());
// Frames the timeline and the curve panel show: past the last key by the frames between keys.
const viewLength = () => Math.max(lastKey() + state.framesBetween, 50);

// A change to the session; the answer's revision is remembered so that our own change events
// are not fetched again.
async function mutate(method, path, body, { gesture } = {}) {
  const headers = gesture ? { 'X-Mien-Gesture': gesture } : {};
  state.inflight = (state.inflight || 0) + 1;
  try {
    const reply = await api.request(method, api.sessionPath(path), { body, headers });
    if (reply && typeof reply.revision === 'number') state.revision = Math.max(state.revision, reply.revision);
    return reply;
  } finally {
    state.inflight -= 1;
    if (state.inflight === 0 && state.eventRevision > state.revision) followEvents();
  }
}

// ---- sessions ---------------------------------------------------------------------------------
const models = new ModelPicker($('model'), api);

// Shows model `id`'s rest mesh and textures in the view (once per model).
async function showModel(id) {
  if (state.modelId === id) return;
  const [detail, mesh] = await Promise.all([api.get(`/models/${id}`), api.get(`/models/${id}/mesh`)]);
  viewport.setModel(mesh, detail.framing); // the head, not a full-body avatar's body
  state.modelId = id;
}

// Resumes this browser's session, or starts one (on `model`, or the built-in head).
async function startSession({ fresh = false, model } = {}) {
  stopPlayback();
  if (state.events) state.events.close();
  let saved = null;
  try {
    saved = JSON.parse(localStorage.getItem(kStorageKey) || 'null');
  } catch {
    saved = null;
  }
  api.session = null;
  if (saved && saved.id && saved.token && !fresh) {
    api.session = saved;
    try {
      state.session = await api.get(api.sessionPath());
    } catch (e) {
      if (!(e instanceof ApiError) || e.status === 0) throw e;
      api.session = null; // gone, expired or not ours: start a new one
      message('The last session is no longer on the server; a new one was started.', 'info');
    }
  }
  if (!api.session) {
    const created = await api.request('POST', '/sessions', model ? { body: { model } } : {});
    api.session = { id: created.id, token: created.token };
    localStorage.setItem(kStorageKey, JSON.stringify(api.session));
    state.session = created;
  }
  state.revision = state.session.revision;
  state.eventRevision = 0;
  state.frame = 0;
  state.live = true;
  state.clip = null;
  $('session-label').textContent = `session ${api.session.id.slice(0, 8)}`;
  $('session-label').title = `Session ${api.session.id}: this browser resumes it when the page is reopened`;
  state.events = openEvents(api, onEvent);
  await showModel(state.session.model);
  await models.refresh(state.session.model);
  applyState();
  await refreshMesh();
}

// An avatar from a file: uploaded, then a new session animates it.
async function uploadModel(file) {
  const created = await models.upload(file);
  message(`Uploaded “${created.name}”: it drives ${created.driven_parameters.length} parameters.`, 'info');
  await startSession({ fresh: true, model: created.id });
}

function onEvent(event) {
  if (event.type === 'deleted') {
    message('This session was deleted on the server. Use “New session” to start another.', 'error', 0);
    return;
  }
  // 'hello' opens each stream with the revision now: after a reconnect (to another replica, when
  // the one it was on went away) it is how changes made meanwhile are caught up.
  if (event.type !== 'change' && event.type !== 'hello') return;
  let data = {};
  try {
    data = JSON.parse(event.data);
  } catch {
    return;
  }
  state.eventRevision = Math.max(state.eventRevision || 0, data.revision);
  // While our own change is in flight its event may come first: decide when the answer is in.
  if (!state.inflight) followEvents();
}

// Another editor (or a script) changed the session: show its state.
function followEvents() {
  if (!(state.eventRevision > state.revision)) return;
  state.revision = state.eventRevision;
  refreshState().catch((e) => showError(e, 'Following another editor'));
}

// Reads the whole state again and shows it (after undo/redo, another tab's change, a load…).
async function refreshState({ keepSliders = false } = {}) {
  let s = await api.get(api.sessionPath());
  // Answered before a change of ours landed (its reply came first): that state is already old.
  for (let tries = 0; s.revision < state.revision && tries < 5; tries++) s = await api.get(api.sessionPath());
  state.session = s;
  state.revision = Math.max(state.revision, s.revision);
  state.clip = null;
  applyState({ keepSliders });
  await speech.refresh();
  if (!state.live && animated()) await showFrameValues();
  await refreshMesh();
}

// ---- the mesh and the server's frame ------------------------------------------------------------
const revisionOf = (response) => Number((/r(\d+)/.exec(response.headers.get('ETag') || '') || [0, 0])[1]);

// Shows a fetched mesh; state.meshRevision keeps a late answer from replacing a newer one.
function showMesh({ revision, buffer }) {
  state.meshRevision = revision;
  viewport.setVertices(buffer);
  refreshServerImage();
}

let meshBusy = false;
let meshAgain = false;
async function refreshMesh() {
  if (meshBusy) {
    meshAgain = true;
    return;
  }
  meshBusy = true;
  try {
    do {
      meshAgain = false;
      const editedAt = state.appliedEditAt; // the first slider edit this mesh shows, if any
      state.appliedEditAt = null;
      const query = state.live || !animated() ? '' : `&frame=${state.frame}`;
      const response = await api.get(api.sessionPath(`/mesh?format=f32${query}`), { raw: 'response' });
      showMesh({ revision: revisionOf(response), buffer: await response.arrayBuffer() });
      if (editedAt !== null) viewport.drawn().then(() => stats.editLatencies.push(performance.now() - editedAt));
    } while (meshAgain);
  } catch (e) {
    showError(e, 'Fetching the mesh');
  } finally {
    meshBusy = false;
  }
}

let imageBusy = false;
let imageAgain = false;
let imageUrl = null;
async function refreshServerImage() {
  if (!$('server-render').checked) return;
  if (imageBusy) {
    imageAgain = true;
    return;
  }
  imageBusy = true;
  try {
    do {
      imageAgain = false;
      const view = $('server-view');
      const ratio = window.devicePixelRatio || 1;
      const w = Math.min(2048, Math.max(16, Math.round(view.clientWidth * ratio)));
      const h = Math.min(2048, Math.max(16, Math.round(view.clientHeight * ratio)));
      const frame = state.live || !animated() ? '' : `&frame=${state.frame}`;
      const blob = await api.get(api.sessionPath(`/frame.png?width=${w}&height=${h}${frame}`), { raw: 'blob' });
      if (imageUrl) URL.revokeObjectURL(imageUrl);
      imageUrl = URL.createObjectURL(blob);
      $('server-image').src = imageUrl;
    } while (imageAgain);
  } catch (e) {
    showError(e, 'The server render');
  } finally {
    imageBusy = false;
  }
}

// ---- controls (lil-gui) -------------------------------------------------------------------------
const gui = new GUI({ container: $('controls'), title: 'Face', width: 300 });
const ui = {
  parameters: {}, // name → controller
  values: {},
  scene: {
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

function buildControls() {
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
    blend.add(ui.blend, name, 0, 1, 0.05).domElement.dataset.blend = name;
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
function applyState({ keepSliders = false } = {}) {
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

function setSliders(values) {
  state.shown = { ...values };
  for (const [name, c] of Object.entries(ui.parameters)) {
    if (!(name in values)) continue;
    ui.values[name] = values[name];
    c.updateDisplay();
  }
}

// ---- editing ------------------------------------------------------------------------------------
// Slider changes are merged while one request is in flight, so a drag sends as fast as the
// server answers; all of one drag carry one gesture id and undo as one step.
// `.settled()` resolves once everything pushed so far has been sent.
function coalescing(send) {
  let pending = null;
  let running = null;
  const push = (partial) => {
    pending = { ...(pending || {}), ...partial };
    if (running) return;
    running = (async () => {
      while (pending) {
        const next = pending;
        pending = null;
        try {
          await send(next);
        } catch (e) {
          showError(e);
        }
      }
      running = null;
    })();
  };
  push.settled = () => running || Promise.resolve();
  return push;
}
function gesture() {
  if (!state.gesture) state.gesture = `g${Date.now().toString(36)}-${++state.gestures}`;
  return state.gesture;
}
function endGesture() {
  state.gesture = null;
}

// Each batch is a PATCH and, at the same time, a GET of the mesh "after" the revision we know:
// the server answers it as soon as the PATCH lands, so the face is redrawn one round trip after
// the edit instead of two. The next batch does not wait for the mesh.
const sendParameters = coalescing(async (values) => {
  const editedAt = state.editAt;
  state.editAt = null;
  const cancel = new AbortController();
  const meshed = api
    .get(api.sessionPath(`/mesh?format=f32&after=${state.revision}`), { raw: 'response', signal: cancel.signal })
    .then(async (response) => ({ revision: revisionOf(response), buffer: await response.arrayBuffer() }))
    .catch(() => null); // a failed PATCH cancels it; a failed GET falls back to refreshMesh below
  let reply;
  try {
    reply = await mutate('PATCH', '/parameters', values, { gesture: gesture() });
  } catch (e) {
    cancel.abort();
    throw e;
  }
  state.session.parameters = reply.parameters;
  state.session.revision = reply.revision;
  meshed.then((mesh) => {
    if (!state.live) return;
    if (!mesh || mesh.revision < reply.revision) {
      // Another change came first (that mesh is older than ours): fetch ours.
      if (state.appliedEditAt === null) state.appliedEditAt = editedAt;
      refreshMesh();
    } else if (mesh.revision > state.meshRevision) {
      showMesh(mesh);
      if (editedAt !== null) viewport.drawn().then(() => stats.editLatencies.push(performance.now() - editedAt));
    }
  });
});

function editParameter(name, value) {
  if (state.editAt === null) state.editAt = performance.now();
  state.plotted.add(name);
  let values = { [name]: value };
  if (!state.live && animated()) {
    // Editing from a sampled frame starts from what the sliders show there.
    values = { ...state.shown, [name]: value };
    state.live = true;
    viewport.setScene(state.session.scene); // the session's own light again, not the frame's
  }
  state.shown[name] = value;
  sendParameters(values);
}

const sendScene = coalescing(async (scene) => {
  const reply = await mutate('PATCH', '/scene', scene, { gesture: gesture() });
  state.session.scene = reply.scene;
  viewport.setScene(reply.scene);
  refreshServerImage();
});

function editScene() {
  const l = ui.scene.light;
  const m = ui.scene.material;
  const scene = {
    light: { position: [l.x, l.y, l.z], color: [...l.color], ambient: l.ambient },
    material: { diffuse: [...m.diffuse], specular: [...m.specular], shininess: m.shininess },
    background: [...ui.scene.background],
  };
  viewport.setScene({ ...state.session.scene, ...scene }); // immediate feedback
  sendScene(scene);
}

// ---- frames and key frames ---------------------------------------------------------------------
// The sampled parameters and light at the playhead: the sliders show them, and the view is lit
// as the frame is (a key frame may hold the light).
async function showFrameValues() {
  const sampled = await api.get(api.sessionPath(`/parameters?frame=${state.frame}`));
  setSliders(sampled.parameters);
  viewport.setLight(sampled.light.position, sampled.light.color);
}

const goToFrame = guarded('Going to the frame', async (frame, { scrub = true } = {}) => {
  state.frame = Math.max(0, Math.round(frame));
  // Scrubbing plays a grain of the sound at the playhead, as video editors do.
  if (scrub && !state.playing && sound.ready) sound.scrub(state.frame / state.session.animation.fps);
  timeline.setFrame(state.frame);
  curves.setFrame(state.frame);
  updateCounter();
  updateKeyButtons();
  if (!animated()) return;
  state.live = false;
  await showFrameValues();
  await refreshMesh();
});

function updateCounter() {
  const end = animated() ? ` / ${lastKey()}` : '';
  $('frame-counter').textContent = `frame ${state.frame}${end}`;
}

// Cheap enough for every played frame: the DOM is touched only when something changes.
function updateKeyButtons() {
  const here = keyFrames().includes(state.frame);
  const label = here ? '◆ Update key frame' : '◆ Set key frame';
  if ($('set-key').textContent !== label) $('set-key').textContent = label;
  const disabled = timeline.selected === null && !here;
  if ($('delete-key').disabled !== disabled) $('delete-key').disabled = disabled;
}

const setKey = guarded('Setting the key frame', async () => {
  await sendParameters.settled(); // a value typed just before pressing K belongs in the key
  const live = state.live || !animated();
  const parameters = live ? { ...state.session.parameters } : { ...state.shown };
  const body = { parameters };
  if ($('key-light').checked) body.light = true;
  const f = state.frame;
  // The paper's workflow: pose, key, and the playhead moves on to where the next key goes (at
  // once: a scrub while the key is being stored wins); the view keeps the pose just keyed.
  const next = f + state.framesBetween;
  state.frame = next;
  timeline.setFrame(next);
  updateCounter();
  const one = { gesture: `key-${Date.now().toString(36)}` }; // the key and the pose undo together
  if (keyFrames().includes(f)) await mutate('PUT', `/keyframes/${f}`, body, one);
  else await mutate('POST', '/keyframes', { frame: f, ...body }, one);
  if (!live) await mutate('PUT', '/parameters', parameters, one);
  if (state.frame === next) state.live = true;
  await refreshState();
});

async function deleteKey(frame) {
  await mutate('DELETE', `/keyframes/${frame}`);
  timeline.selected = null;
  await refreshState();
}

// ---- curves -------------------------------------------------------------------------------------
function buildCurveChoice() {
  const box = $('curve-choice');
  box.replaceChildren();
  for (const p of state.model.parameters) {
    const label = document.createElement('label');
    const input = Object.assign(document.createElement('input'), { type: 'checkbox', value: p.name });
    input.checked = state.plotted.has(p.name);
    const swatch = Object.assign(document.createElement('span'), { className: 'swatch' });
    input.onchange = () => {
      if (input.checked) state.plotted.add(p.name);
      else state.plotted.delete(p.name);
      scheduleCurves();
    };
    label.append(input, swatch, document.createTextNode(p.label));
    label.dataset.curve = p.name;
    box.append(label);
  }
}

let curveTimer = null;
function scheduleCurves() {
  clearTimeout(curveTimer);
  curveTimer = setTimeout(guarded('Plotting the curves', drawCurves), 120);
}
async function drawCurves() {
  const names = state.model.parameters.map((p) => p.name).filter((n) => state.plotted.has(n));
  const labels = Object.fromEntries(state.model.parameters.map((p) => [p.name, p.label]));
  const order = names;
  document.querySelectorAll('#curve-choice label').forEach((label) => {
    const i = order.indexOf(label.dataset.curve);
    label.classList.toggle('on', i >= 0);
    label.querySelector('input').checked = i >= 0;
    label.querySelector('.swatch').style.background = i >= 0 ? kCurveColors[i % kCurveColors.length] : 'transparent';
  });
  if (names.length === 0) return;
  const to = viewLength();
  const step = Math.max(0.25, to / 800);
  const data = await api.get(
    api.sessionPath(`/curves?parameters=${names.join(',')}&from=0&to=${to}&step=${step}`),
  );
  // Parameters of one range are plotted in their units; a mix of ranges as fractions of each
  // one's range, so that a 0..1 smile is not flattened beside a 0..25° jaw.
  const plotted = state.model.parameters.filter((p) => state.plotted.has(p.name));
  const sameRange = plotted.every((p) => p.min === plotted[0].min && p.max === plotted[0].max);
  if (!sameRange) {
    for (const p of plotted) {
      const scale = (v) => (v - p.min) / (p.max - p.min);
      data.curves[p.name] = data.curves[p.name].map(scale);
      data.keys[p.name] = data.keys[p.name].map(([f, v]) => [f, scale(v)]);
    }
  }
  const range = sameRange ? [plotted[0].min, plotted[0].max] : [0, 1];
  curves.set(data, names, labels, range, sameRange ? plotted[0].unit || '' : 'fraction of each range');
  curves.setFrame(state.frame);
}

// ---- playback -----------------------------------------------------------------------------------
async function prefetchClip() {
  const revision = state.revision;
  if (state.clip && state.clip.revision === revision) return state.clip;
  const frames = lastKey() + 1;
  const buffers = [];
  for (let from = 0; from < frames; from += kClipChunk) {
    const to = Math.min(frames - 1, from + kClipChunk - 1);
    buffers.push(await api.get(api.sessionPath(`/clip?from=${from}&to=${to}&step=1`), { raw: 'arraybuffer' }));
  }
  // The sampled values too, so that the sliders follow the playback.
  const names = state.model.parameters.map((p) => p.name);
  const sampled = await api.get(
    api.sessionPath(`/curves?parameters=${names.join(',')}&from=0&to=${frames - 1}&step=1&light=true`),
  );
  state.clip = { revision, frames, buffers, values: sampled.curves, light: sampled.light };
  return state.clip;
}

const play = guarded('Playing', async () => {
  if (state.playing) return;
  if (!animated()) throw new Error('set at least two key frames (or speak, or turn on idle life) to play an animation');
  $('play').disabled = true;
  sound.audio(); // inside the click: browsers start sound only after a user gesture
  let clip;
  try {
    clip = await prefetchClip();
    await sound.load(api, state.revision, speechClips().length > 0);
  } finally {
    $('play').disabled = false;
  }
  state.playing = true;
  state.live = false;
  const fps = state.session.animation.fps;
  let start = state.frame >= clip.frames - 1 ? 0 : state.frame;
  stats.sync = [];
  let syncT0 = null;
  // With sound, the sound is the clock: the frame is where the audio is.
  const withSound = sound.ready;
  if (withSound) sound.start(start / fps);
  // The clock starts when the first frame is on screen: its draw may be slow (a new clip buffer),
  // and counting from before it would skip frames at once.
  let t0 = null;
  let shownFrame = null;
  let slidersAt = 0;
  stats.playback = { shown: 0, dropped: 0, gaps: [] }; // gaps: frames that came after a drop
  const tick = (now) => {
    if (!state.playing) return;
    let f = start;
    if (withSound) {
      // The sound ending is the clip's end.
      const heard = sound.position(now);
      f = heard === null ? clip.frames : Math.max(0, Math.floor(heard * fps + 1e-6));
    } else if (shownFrame !== null) {
      if (t0 === null) t0 = now;
      f = start + Math.max(0, Math.floor(((now - t0) / 1000) * fps));
    }
    if (f >= clip.frames) {
      if ($('loop').checked) {
        start = 0;
        t0 = now;
        f = 0;
        shownFrame = -1;
        syncT0 = null;
        if (withSound) sound.start(0);
      } else {
        f = clip.frames - 1;
        state.playing = false;
        sound.stop();
      }
    }
    if (f !== shownFrame) {
      // A frame that was due but never drawn: the display fell behind the clip.
      if (shownFrame !== null && f > shownFrame + 1) {
        stats.playback.dropped += f - shownFrame - 1;
        stats.playback.gaps.push(f);
      }
      stats.playback.shown += 1;
      shownFrame = f;
      // For the tests: the shown frame, the sound's frame by the context's own clock (less its
      // output latency) and the wall clock's since the sound started.
      if (withSound && sound.playing && stats.sync.length < 20000) {
        const c = sound.context;
        const latency = (c.baseLatency || 0) + (c.outputLatency || 0);
        if (syncT0 === null) syncT0 = { now, frame: f };
        stats.sync.push([f, (c.currentTime - latency - sound.startedAt) * fps, syncT0.frame + ((now - syncT0.now) / 1000) * fps]);
      }
      state.frame = f;
      viewport.setVertices(clip.buffers[Math.floor(f / kClipChunk)], f % kClipChunk);
      viewport.setLight(clip.light.position[f], clip.light.color[f]);
      // The sliders follow at 10 Hz: enough to read, and the DOM work stays off most frames.
      if (now - slidersAt > 100 || !state.playing) {
        slidersAt = now;
        setSliders(Object.fromEntries(Object.entries(clip.values).map(([name, values]) => [name, values[f]])));
      }
      timeline.setFrame(f);
      curves.setFrame(f);
      updateCounter();
      updateKeyButtons();
      refreshServerImage();
    }
    if (state.playing) requestAnimationFrame(tick);
    else goToFrame(state.frame, { scrub: false });
  };
  requestAnimationFrame(tick);
});

function stopPlayback() {
  state.playing = false;
  sound.stop();
}

// ---- files --------------------------------------------------------------------------------------
const { saveAnimation, loadAnimation, savePicture, exportAnimation } = fileActions({
  api,
  state,
  mutate,
  refreshState,
  animated,
});

// ---- speech -------------------------------------------------------------------------------------
const speech = new SpeechPanel({
  api,
  mutate,
  refresh: () => refreshState(),
  showAnimation: () => (state.live = false),
  frame: () => state.frame,
  clips: speechClips,
  fps: () => state.session.animation.fps,
  lastFrame: () => lastKey(),
  revision: () => state.revision,
  timeline,
  sound,
  guarded,
  message,
  showError,
});

// ---- undo / redo --------------------------------------------------------------------------------
const step = (back) =>
  guarded(back ? 'Undo' : 'Redo', async () => {
    try {
      await mutate('POST', back ? '/undo' : '/redo');
    } catch (e) {
      if (e instanceof ApiError && e.status === 409) {
        message(back ? 'Nothing to undo.' : 'Nothing to redo.', 'info', 2);
        return;
      }
      throw e;
    }
    await refreshState();
  });
const undo = step(true);
const redo = step(false);

// ---- wiring -------------------------------------------------------------------------------------
function wire() {
  $('new-session').onclick = guarded('Starting a session', () =>
    startSession({ fresh: true, model: state.session ? state.session.model : undefined }),
  );
  $('model').onchange = guarded('Changing the model', () => startSession({ fresh: true, model: $('model').value }));
  $('upload-model').onchange = (e) => {
    const file = e.target.files[0];
    e.target.value = '';
    if (file) guarded('Uploading the avatar', uploadModel)(file);
  };
  $('undo').onclick = undo;
  $('redo').onclick = redo;
  $('mode').onchange = guarded('Changing the mode', async () => {
    const reply = await mutate('PATCH', '/scene', { mode: $('mode').value });
    state.session.scene = reply.scene;
    viewport.setScene(reply.scene);
    refreshServerImage();
  });
  $('server-render').onchange = () => {
    $('server-view').hidden = !$('server-render').checked;
    refreshServerImage();
  };
  $('save-animation').onclick = saveAnimation;
  $('load-animation').onchange = (e) => {
    const file = e.target.files[0];
    e.target.value = '';
    if (file) loadAnimation(file);
  };
  $('save-picture').onclick = savePicture;
  $('export').onclick = exportAnimation;
  $('play').onclick = play;
  $('pause').onclick = () => stopPlayback();
  $('stop').onclick = () => {
    stopPlayback();
    goToFrame(0, { scrub: false });
  };
  speech.wire();
  $('set-key').onclick = setKey;
  $('delete-key').onclick = guarded('Deleting the key frame', () =>
    deleteKey(timeline.selected !== null ? timeline.selected : state.frame),
  );
  document.addEventListener('keydown', (e) => {
    const typing = ['INPUT', 'SELECT', 'TEXTAREA'].includes(e.target.tagName);
    const mod = e.ctrlKey || e.metaKey;
    if (mod && e.key.toLowerCase() === 'z') {
      if (typing && e.target.type === 'text') return;
      e.preventDefault();
      (e.shiftKey ? redo : undo)();
    } else if (mod && e.key.toLowerCase() === 'y') {
      e.preventDefault();
      redo();
    } else if (typing) {
      return;
    } else if (e.key === ' ') {
      e.preventDefault();
      if (state.playing) stopPlayback();
      else play();
    } else if (e.key === 'k' || e.key === 'K') {
      setKey();
    } else if (e.key === 'ArrowLeft' || e.key === 'ArrowRight') {
      goToFrame(state.frame + (e.key === 'ArrowLeft' ? -1 : 1));
    } else if (e.key === 'Delete' && timeline.selected !== null) {
      deleteKey(timeline.selected).catch((err) => showError(err, 'Deleting the key frame'));
    }
  });
}

async function main() {
  const [model, presets] = await Promise.all([api.get('/model'), api.get('/expressions')]);
  state.model = model;
  state.presets = presets.expressions;
  buildControls();
  buildCurveChoice();
  wire();
  await speech.loadVoices();
  await startSession();
  document.body.dataset.ready = 'true'; // for tests and scripts: the editor is up
}

main().catch((e) => showError(e, 'Starting the editor'));
