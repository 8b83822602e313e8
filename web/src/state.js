// The editor's state, the views every part draws into, and what is derived from the session.
// Every value shown comes from the server; the browser does no face math.
import { Api } from './api.js';
import { CurvePanel } from './curves.js';
import { SoundTrack } from './sound.js';
import { Timeline } from './timeline.js';
import { Viewport } from './viewport.js';

export const $ = (id) => document.getElementById(id);
export const api = new Api();
// ---- state ------------------------------------------------------------------------------------
export const state = {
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
  liveChannel: false, // Live is on: the view shows the live channel's frames
};

// Measurements the e2e tests read (window.mien.stats): slider edit → redrawn face, in ms, and
// frames skipped during playback.
// During playback with sound, `sync` holds [shown frame, the audio's frame] pairs.
export const stats = { editLatencies: [], playback: { shown: 0, dropped: 0, gaps: [] }, sync: [] };
export const sound = new SoundTrack();
window.mien = { stats, sound };
const debug = window.mien;

export const viewport = new Viewport($('webgl-view'));
debug.viewport = viewport; // for the console and the benchmarks
export const curves = new CurvePanel($('curve-plot'));
debug.curves = curves; // the e2e tests find its keys and handles
// The timeline's handlers are the key-frame editing's (keyframes.js fills them in).
export const timelineHandlers = {};
export const timeline = new Timeline($('timeline'), timelineHandlers);
debug.timeline = timeline; // the e2e tests read what it shows

export const keyFrames = () => state.session.animation.keyframes.map((k) => k.frame);
export const speechClips = () => (state.session ? state.session.animation.speech || [] : []);
const speechEnd = () => Math.max(0, ...speechClips().map((c) => c.start + c.duration * state.session.animation.fps));
// The animation's last frame: its last key or the end of its last speech clip.
// Idle life alone runs 10 seconds, as the server's Animation::last_frame() says (kIdleOnlySeconds).
const kIdleOnlySeconds = 10;
const idleOn = () => Boolean(state.session && state.session.animation.idle && state.session.animation.idle.enabled);
export const lastKey = () => {
  const end = Math.max(0, ...keyFrames(), speechEnd());
  return Math.ceil(end <= 0 && idleOn() ? kIdleOnlySeconds * state.session.animation.fps : end);
};
export const animated = () =>
  state.session && (state.session.animation.keyframes.length > 0 || speechClips().length > 0 || idleOn());
// Frames the timeline and the curve panel show: past the last key by the frames between keys.
export const viewLength = () => Math.max(lastKey() + state.framesBetween, 50);
