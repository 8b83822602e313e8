// Playback: the clip fetched in chunks, then drawn frame by frame against the sound or the clock.
import { setSliders } from './controls.js';
import { goToFrame, updateCounter, updateKeyButtons } from './keyframes.js';
import { guarded } from './messages.js';
import { $, animated, api, curves, lastKey, sound, speechClips, state, stats, timeline, viewport } from './state.js';
import { refreshServerImage } from './view.js';

const kClipChunk = 300; // frames per /clip request while prefetching for playback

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

export const play = guarded('Playing', async () => {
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

export function stopPlayback() {
  state.playing = false;
  sound.stop();
}
