// Slider and scene edits, sent as fast as the server answers and undone a drag at a time.
import { ui } from './controls.js';
import { showError } from './messages.js';
import { mutate } from './session.js';
import { animated, api, state, stats, viewport } from './state.js';
import { refreshMesh, refreshServerImage, revisionOf, showMesh } from './view.js';

// Slider changes are merged while one request is in flight, so a drag sends as fast as the
// server answers; all of one drag carry one gesture id and undo as one step. Changes of two
// gestures (two key presses on a slider) are never merged: each is sent, and undone, on its own.
// The gesture is taken when a change is made, not when it is sent (a gesture ended meanwhile
// would otherwise be taken up again by the next one).
// `.settled()` resolves once everything pushed so far has been sent.
function coalescing(send) {
  const queue = []; // [{ gesture, partial }], one per gesture
  let running = null;
  const push = (partial) => {
    const id = gesture();
    const last = queue[queue.length - 1];
    if (last && last.gesture === id) last.partial = { ...last.partial, ...partial };
    else queue.push({ gesture: id, partial });
    if (running) return;
    running = (async () => {
      while (queue.length) {
        const next = queue.shift();
        try {
          await send(next.partial, next.gesture);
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
export function endGesture() {
  state.gesture = null;
}

// Each batch is a PATCH and, at the same time, a GET of the mesh "after" the revision we know:
// the server answers it as soon as the PATCH lands, so the face is redrawn one round trip after
// the edit instead of two. The next batch does not wait for the mesh.
export const sendParameters = coalescing(async (values, id) => {
  const editedAt = state.editAt;
  state.editAt = null;
  const cancel = new AbortController();
  const meshed = api
    .get(api.sessionPath(`/mesh?format=f32&after=${state.revision}`), { raw: 'response', signal: cancel.signal })
    .then(async (response) => ({ revision: revisionOf(response), buffer: await response.arrayBuffer() }))
    .catch(() => null); // a failed PATCH cancels it; a failed GET falls back to refreshMesh below
  let reply;
  try {
    reply = await mutate('PATCH', '/parameters', values, { gesture: id });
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

export function editParameter(name, value) {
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

const sendScene = coalescing(async (scene, id) => {
  const reply = await mutate('PATCH', '/scene', scene, { gesture: id });
  // A camera move made since is still to be sent: the view stays where it is meanwhile.
  if (cameraTimer !== null) reply.scene.camera = state.session.scene.camera;
  state.session.scene = reply.scene;
  viewport.setScene(reply.scene);
  refreshServerImage();
});

// The session's camera: the orbit, the wheel, the Camera sliders, the framing menu and the reset
// move it (a later move supersedes one still waiting to be sent), and the
// server's frames and exports show what the view shows. A wheel's turns come as many short
// gestures; those within kCameraQuietMs are sent as one and undo as one.
const kCameraQuietMs = 200;
let cameraTimer = null;
export function editCamera(view, { now = false } = {}) {
  state.session.scene = { ...state.session.scene, camera: { ...state.session.scene.camera, ...view } };
  viewport.setCamera(state.session.scene.camera);
  showCamera(state.session.scene.camera);
  clearTimeout(cameraTimer);
  const send = () => {
    cameraTimer = null;
    sendScene({ camera: view });
    endGesture();
  };
  if (now) send();
  else cameraTimer = setTimeout(send, kCameraQuietMs);
}
export function showCamera(camera) {
  Object.assign(ui.scene.camera, { azimuth: camera.azimuth, elevation: camera.elevation, zoom: camera.zoom ?? 1 });
  state.cameraFolder?.controllers.forEach((c) => c.updateDisplay());
}

export function editScene() {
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
