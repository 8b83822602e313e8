// The editor's files: the animation saved and loaded as JSON, the server's picture of a frame,
// and exports (WebM, GIF, glTF) through the export job, with its progress bar.
import { ApiError, download } from './api.js';
import { guarded, message } from './messages.js';

const $ = (id) => document.getElementById(id);

// Each export format's file, and the size its dialog proposes: the video at 512 px (VP9 keeps a
// face sharp there for little), the GIF at 256 px (its palette frames grow fast with size); glTF
// for engines is not rendered (no size, fps or quality).
const exportFormats = {
  webm: { size: 512, file: 'mien-animation.webm', rendered: true, video: true },
  gif: { size: 256, file: 'mien-animation.gif', rendered: true },
  'png-frames': { size: 512, file: 'mien-frames.tar', rendered: true },
  glb: { file: 'mien-animation.glb', gltf: true },
};

// Opens a <dialog> and resolves with the button that closed it ('' for Escape).
function ask(dialog) {
  return new Promise((resolve) => {
    dialog.addEventListener('close', () => resolve(dialog.returnValue), { once: true });
    dialog.returnValue = '';
    dialog.showModal();
  });
}

// A number field's value, or undefined when it is empty (the server's default then).
function optionalNumber(id) {
  const text = $(id).value.trim();
  if (text === '') return undefined;
  const value = Number(text);
  if (!Number.isFinite(value)) throw new Error(`${$(id).closest('label').textContent.trim()}: '${text}' is not a number`);
  return value;
}

// The export dialog follows its format: the picture and video fields only where they apply, and
// the proposed size of each format until the user changes it.
function wireExportDialog() {
  let sizeTouched = false;
  for (const id of ['export-width', 'export-height']) $(id).addEventListener('input', () => (sizeTouched = true));
  const follow = () => {
    const f = exportFormats[$('export-format').value];
    $('export-dialog').querySelector('.rendered').disabled = !f.rendered;
    $('export-dialog').querySelector('.video').disabled = !f.video;
    $('export-dialog').querySelector('.gltf').disabled = !f.gltf;
    if (f.size && !sizeTouched) $('export-width').value = $('export-height').value = String(f.size);
  };
  $('export-format').addEventListener('change', follow);
  follow();
}

// The actions, over the editor's session: `mutate` changes it, `refreshState` shows it again,
// `animated()` says whether it has anything that moves.
export function fileActions({ api, state, mutate, refreshState, animated }) {
  const saveAnimation = guarded('Saving the animation', async () => {
    const text = await api.get(api.sessionPath('/animation'), { raw: 'text' });
    const animation = JSON.parse(text);
    delete animation.revision;
    download(new Blob([JSON.stringify(animation, null, 2) + '\n'], { type: 'application/json' }), 'animation.json');
  });

  const loadAnimation = guarded('Loading the animation', async (file) => {
    const text = await file.text();
    try {
      JSON.parse(text);
    } catch (e) {
      throw new Error(`${file.name} is not JSON (${e.message})`);
    }
    try {
      await mutate('PUT', '/animation', text);
    } catch (e) {
      if (e instanceof ApiError && e.status === 422) throw new ApiError(422, e.problem, `${file.name} was not loaded:\n${e.message}`);
      throw e;
    }
    state.frame = 0;
    state.live = false;
    await refreshState();
    message(`Loaded ${file.name}.`, 'info');
  });

  const savePicture = guarded('Saving the picture', async () => {
    if ((await ask($('picture-dialog'))) !== 'save') return;
    const format = $('picture-format').value;
    const width = optionalNumber('picture-width') ?? 640, height = optionalNumber('picture-height') ?? 640;
    const frame = state.live || !animated() ? '' : `&frame=${state.frame}`;
    const blob = await api.get(api.sessionPath(`/frame.${format}?width=${width}&height=${height}${frame}`), { raw: 'blob' });
    download(blob, `mien-frame-${state.frame}.${format}`);
  });

  wireExportDialog();
  const exportAnimation = guarded('Exporting the animation', async () => {
    if ((await ask($('export-dialog'))) !== 'export') return;
    const format = $('export-format').value;
    // A glb of a still face is the head in its pose; the pictures need something that moves.
    if (format !== 'glb' && !animated()) throw new Error('set key frames (or speak, or turn on idle life) first: the export renders the animation');
    const f = exportFormats[format];
    const body = { format, from: optionalNumber('export-from'), to: optionalNumber('export-to') };
    if (f.rendered)
      Object.assign(body, { width: optionalNumber('export-width'), height: optionalNumber('export-height'), fps: optionalNumber('export-fps') });
    if (f.video)
      Object.assign(body, { crf: optionalNumber('export-crf'), bitrate: optionalNumber('export-bitrate'), speed: optionalNumber('export-speed') });
    if (f.gltf && $('export-rest-pose').value === 'file') body.rest_pose = 'file';
    for (const k of Object.keys(body)) if (body[k] === undefined) delete body[k];
    const button = $('export');
    const progress = $('export-progress');
    button.disabled = true;
    progress.hidden = false;
    progress.value = 0;
    try {
      const job = await api.request('POST', api.sessionPath('/exports'), { body });
      await api.waitForJob(job.id, (status) => {
        progress.value = status.progress;
        progress.title = f.rendered ? `${status.frames_done} of ${status.frames_total} frames` : 'writing the glTF';
      });
      const blob = await api.get(`/jobs/${job.id}/result`, { raw: 'blob' });
      download(blob, f.file);
    } finally {
      button.disabled = false;
      setTimeout(() => (progress.hidden = true), 1500);
    }
  });

  return { saveAnimation, loadAnimation, savePicture, exportAnimation };
}
