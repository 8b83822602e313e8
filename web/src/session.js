// The session: started or resumed, its changes sent (mutate), other editors' changes followed,
// and its whole state read again and shown.
import { ApiError, openEvents } from './api.js';
import { applyState } from './controls.js';
import { showFrameValues } from './keyframes.js';
import { message, showError } from './messages.js';
import { ModelPicker } from './models.js';
import { stopPlayback } from './playback.js';
import { speech } from './speaking.js';
import { $, animated, api, state, viewport } from './state.js';
import { refreshMesh } from './view.js';

const kStorageKey = 'mien.session';

// A change to the session; the answer's revision is remembered so that our own change events
// are not fetched again.
export async function mutate(method, path, body, { gesture } = {}) {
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
  // What each framing shows (the head, not a full-body avatar's body); an older server gives
  // only the bust's.
  viewport.setModel(mesh, detail.framings);
  state.modelId = id;
}

// Resumes this browser's session, or starts one (on `model`, or the built-in head).
export async function startSession({ fresh = false, model } = {}) {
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
  await speech.refresh(); // the timeline's viseme strip and the sound are this session's, not the last one's
  await refreshMesh();
}

// The session's model again after its rig changed: its framings and the deformed mesh.
export async function reloadModel() {
  state.modelId = null;
  await showModel(state.session.model);
  await models.refresh(state.session.model);
  await refreshMesh();
}

// An avatar from a file: uploaded, then a new session animates it.
export async function uploadModel(file) {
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
export async function refreshState({ keepSliders = false } = {}) {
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
