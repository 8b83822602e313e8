// The editor's messages: errors and notices in plain words, stacked at the corner; every action
// from a button or key runs guarded, so its failure is shown, never lost.
import { ApiError } from './api.js';

export function message(text, kind = 'error', seconds = kind === 'error' ? 12 : 4) {
  const box = document.createElement('div');
  box.className = `message ${kind}`;
  const lines = String(text).split('\n');
  if (lines.length > 1) {
    const list = document.createElement('ul');
    for (const line of lines) list.append(Object.assign(document.createElement('li'), { textContent: line }));
    box.append(list);
  } else {
    box.append(document.createTextNode(text));
  }
  const close = Object.assign(document.createElement('button'), { className: 'close', textContent: '×' });
  close.setAttribute('aria-label', 'Dismiss');
  close.onclick = () => box.remove();
  box.append(close);
  document.getElementById('messages').append(box);
  if (seconds) setTimeout(() => box.remove(), seconds * 1000);
  return box;
}
export function showError(e, what) {
  const text = e instanceof ApiError ? e.message : String(e && e.message ? e.message : e);
  message(what ? `${what}: ${text}` : text, 'error');
}
// Runs an action from a button or key; its failure is shown, never lost.
export function guarded(what, action) {
  return async (...args) => {
    try {
      await action(...args);
    } catch (e) {
      if (e.name !== 'AbortError') showError(e, what);
    }
  };
}
window.addEventListener('unhandledrejection', (e) => {
  e.preventDefault();
  showError(e.reason);
});
