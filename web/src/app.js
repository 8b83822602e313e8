// The editor: wires the session to the controls, the WebGL view, the timeline and the curve
// panel (state.js, session.js, controls.js, editing.js, keyframes.js, plotting.js,
// playback.js, speaking.js). Every value shown comes from the server.
import { ApiError } from './api.js';
import { buildControls } from './controls.js';
import { editCamera } from './editing.js';
import { fileActions } from './files.js';
import { deleteKey, goToFrame, setKey } from './keyframes.js';
import { guarded, message, showError } from './messages.js';
import { play, stopPlayback } from './playback.js';
import { buildCurveChoice } from './plotting.js';
import { rigActions } from './rig.js';
import { mutate, refreshState, reloadModel, startSession, uploadModel } from './session.js';
import { speech, wireLive } from './speaking.js';
import { $, animated, api, state, timeline, viewport } from './state.js';
import { refreshServerImage } from './view.js';

// ---- files --------------------------------------------------------------------------------------
const { saveAnimation, loadAnimation, savePicture, exportAnimation } = fileActions({
  api,
  state,
  mutate,
  refreshState,
  animated,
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
  $('upload-model-button').onclick = () => $('upload-model').click();
  $('load-animation-button').onclick = () => $('load-animation').click();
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
  // A framing preset stands the camera at its own distance again; the orbit stays.
  $('framing').onchange = () => editCamera({ framing: $('framing').value, zoom: 1 }, { now: true });
  const resetView = () => editCamera({ azimuth: 0, elevation: 0, zoom: 1 }, { now: true });
  $('reset-view').onclick = resetView;
  viewport.onCameraChange = (view) => editCamera(view);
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
  wireLive();
  rigActions({ startSession, reloadModel });
  $('set-key').onclick = setKey;
  $('delete-key').onclick = guarded('Deleting the key frame', () =>
    deleteKey(timeline.selected !== null ? timeline.selected : state.frame),
  );
  document.addEventListener('keydown', (e) => {
    const typing = ['INPUT', 'SELECT', 'TEXTAREA'].includes(e.target.tagName);
    // Space and Enter on a focused control press it (a button, a link, a slider, an open dialog),
    // as everywhere else on the web: they are the editor's shortcuts only when nothing takes them.
    const control = e.target.closest?.('button, a[href], summary, label.button, dialog, [role=button], [role=slider]');
    if (control && (e.key === ' ' || e.key === 'Enter')) return;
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
    } else if (e.key === 'Home') {
      resetView();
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
