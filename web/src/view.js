// The WebGL view's mesh and the server's rendered frame, each fetched one at a time.
import { showError } from './messages.js';
import { $, animated, api, state, stats, viewport } from './state.js';

export const revisionOf = (response) => Number((/r(\d+)/.exec(response.headers.get('ETag') || '') || [0, 0])[1]);

// Shows a fetched mesh; state.meshRevision keeps a late answer from replacing a newer one.
export function showMesh({ revision, buffer }) {
  state.meshRevision = revision;
  if (state.liveChannel) return; // the live channel's frames are the view's while Live is on
  viewport.setVertices(buffer);
  refreshServerImage();
}

let meshBusy = false;
let meshAgain = false;
export async function refreshMesh() {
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
export async function refreshServerImage() {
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
