// The animation's sound track in the browser: GET …/audio.wav decoded into a Web Audio buffer.
// During playback the audio is the clock (SoundTrack.frameAt): frames follow the sound, so the
// two cannot drift apart. Scrubbing plays a short grain at the playhead.

const kScrubSeconds = 0.08;

export class SoundTrack {
  constructor() {
    this.context = null;
    this.buffer = null;
    this.revision = -1;
    this.source = null;
    this.startedAt = 0; // context time at which offset 0 of this run would have played
    this.offset = 0;
    this.runs = 0; // how many times playback started (loops included), for tests
    this.grains = 0; // scrub grains played
  }

  get ready() {
    return this.buffer !== null;
  }

  // The Web Audio context, made on first use (browsers allow sound after a user gesture).
  audio() {
    if (!this.context) this.context = new AudioContext({ latencyHint: 'interactive' });
    if (this.context.state === 'suspended') this.context.resume();
    return this.context;
  }

  // Fetches and decodes the track when the session's revision changed; no clips, no sound.
  async load(api, revision, hasSpeech) {
    if (!hasSpeech) {
      this.stop();
      this.buffer = null;
      this.revision = revision;
      return;
    }
    if (revision === this.revision && this.buffer) return;
    const bytes = await api.get(api.sessionPath('/audio.wav'), { raw: 'arraybuffer' });
    this.buffer = await this.audio().decodeAudioData(bytes);
    this.revision = revision;
  }

  // Plays from `seconds` on; `duration` limits it (a scrub grain).
  start(seconds, duration) {
    if (!this.buffer) return;
    this.stop();
    const context = this.audio();
    const source = context.createBufferSource();
    source.buffer = this.buffer;
    source.connect(context.destination);
    const offset = Math.min(Math.max(0, seconds), this.buffer.duration);
    const when = context.currentTime;
    source.start(when, offset, duration);
    this.source = source;
    this.offset = offset;
    this.startedAt = when - offset;
    if (duration === undefined) this.runs += 1;
    else this.grains += 1;
    source.onended = () => {
      if (this.source === source) this.source = null;
    };
  }

  stop() {
    if (this.source) {
      this.source.onended = null;
      try {
        this.source.stop();
      } catch {
        // already stopped
      }
      this.source = null;
    }
  }

  get playing() {
    return this.source !== null;
  }

  // Where the sound is now, in seconds of the track (null when it is not playing): what is
  // reaching the speakers at performance time `now` (ms), by the context's output timestamp, so
  // the output's latency is allowed for; before the first timestamp, the context's own clock.
  position(now = performance.now()) {
    if (!this.source || !this.context) return null;
    const c = this.context;
    const ts = c.getOutputTimestamp ? c.getOutputTimestamp() : null;
    let heard = c.currentTime;
    if (ts && ts.contextTime > 0 && ts.performanceTime > 0) heard = ts.contextTime + (now - ts.performanceTime) / 1000;
    return Math.max(this.offset, heard - this.startedAt);
  }

  scrub(seconds) {
    if (this.buffer && seconds < this.buffer.duration) this.start(seconds, kScrubSeconds);
  }
}
