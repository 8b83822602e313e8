// The speech panel: speaking text, lip-syncing recordings, the speech clips on the timeline.
import { guarded, message, showError } from './messages.js';
import { mutate, refreshState } from './session.js';
import { SpeechPanel } from './speech.js';
import { api, lastKey, sound, speechClips, state, timeline } from './state.js';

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
});
