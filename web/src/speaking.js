// The speech panel: speaking text, lip-syncing recordings, the speech clips on the timeline, and
// the Live mode (the session's live channel).
import { LiveMode } from './live.js';
import { guarded, message, showError } from './messages.js';
import { mutate, refreshState } from './session.js';
import { SpeechPanel, behaviour } from './speech.js';
import { $, api, lastKey, sound, speechClips, state, stats, timeline, viewport } from './state.js';
import { refreshMesh } from './view.js';

export const live = new LiveMode({
  api,
  viewport,
  voice: () => $('speech-voice').value,
  rate: () => Number($('speech-rate').value),
  behaviour,
  message,
  showError,
  onChange(active) {
    state.liveChannel = active;
    $('live').setAttribute('aria-pressed', String(active));
    $('live').textContent = active ? 'Leave Live' : 'Live';
    $('live-mic').hidden = !active;
    $('live-stop').hidden = !active;
    $('live-mic').setAttribute('aria-pressed', 'false');
    if (!active) refreshMesh(); // the view shows the session again
  },
});
stats.live = live.stats;

export function wireLive() {
  $('live').onclick = guarded('Live', async () => {
    if (live.active) return live.stop();
    await live.start();
    live.typed($('speech-text').value);
    message('Live: type in Say and it is spoken as you type; Enter speaks the rest.', 'info', 4);
  });
  $('speech-text').addEventListener('input', () => live.typed($('speech-text').value));
  $('live-stop').onclick = () => live.interrupt();
  for (const id of ['speech-behaviour', 'speech-behaviour-amount'])
    $(id).addEventListener('change', () => live.configureBehaviour(behaviour()));
  $('live-mic').onclick = guarded('The microphone', async () => {
    const on = $('live-mic').getAttribute('aria-pressed') === 'true';
    if (on) live.stopMic();
    else await live.startMic();
    $('live-mic').setAttribute('aria-pressed', String(!on));
  });
}

export const speech = new SpeechPanel({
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
  live,
});
