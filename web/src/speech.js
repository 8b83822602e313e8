// The speech row and the session's speech clips: Speak, Audio… (a recording or a timing file)
// and Remove, the voice list, the clips (with their visemes) for the timeline, and keeping the
// sound track current. The editor hands in what it shares (web/src/app.js): the API, its change
// and refresh functions, the timeline and the sound.

const $ = (id) => document.getElementById(id);

// A picked file is a timing file by its name (Rhubarb's TSV, the JSON formats); anything else is
// sound, for the server's decoder to judge.
const isTimingFile = (file) => /\.(tsv|txt|json)$/i.test(file.name) || file.type === 'application/json';

// The speaker's face the speech row asks for: on or off, and how much (docs/speech.md).
// What the status line says of a clip said from text: its frames, the feeling its marks chose,
// and the marks that chose nothing (never spoken).
export function speechAdded(text, clip) {
  let said = `Added “${text}”: frames ${clip.start.toFixed(0)}–${clip.end.toFixed(0)}`;
  const felt = [...new Set((clip.expressions ?? []).map((e) => e.name))];
  if (felt.length) said += `, feeling ${felt.join(', ')}`;
  const unknown = clip.unknown_marks ?? [];
  if (unknown.length)
    said += `. Not spoken and no expression: ${unknown.map((m) => `${m.mark} (${m.reason})`).join('; ')}`;
  return said + '.';
}

export function behaviour() {
  const amount = Number($('speech-behaviour-amount').value);
  return {
    enabled: $('speech-behaviour').checked && amount > 0,
    amount: Number.isFinite(amount) ? Math.min(2, Math.max(0, amount)) || 1 : 1,
  };
}

export class SpeechPanel {
  // deps: { api, mutate(method, path, body), refresh(), showAnimation(), frame() → the playhead,
  //         clips() → the session's stored clips, fps(), lastFrame(), revision(),
  //         timeline, sound, guarded(what, action), message(text, kind), showError(e, what),
  //         live (the Live mode, web/src/live.js) }
  constructor(deps) {
    this.deps = deps;
    this.clips = []; // GET /speech: each clip with its visemes and frames
    this.clipsKey = null;
    this.trackKey = null;
    this.speak = deps.guarded('Speaking', (atPlayhead) => this.#speak(atPlayhead));
    this.remove = deps.guarded('Removing the speech', () => this.#remove());
    this.lipSync = deps.guarded('Lip-syncing the recording', (files, atPlayhead) => this.#lipSync(files, atPlayhead));
  }

  wire() {
    $('speak').onclick = (e) => this.speak(e.shiftKey);
    $('speech-text').addEventListener('keydown', (e) => {
      if (e.key === 'Enter') this.speak(e.shiftKey);
    });
    $('delete-speech').onclick = this.remove;
    let atPlayhead = false;
    $('speech-audio').onclick = (e) => {
      atPlayhead = e.shiftKey;
      $('speech-audio-file').click();
    };
    $('speech-audio-file').onchange = (e) => {
      const files = [...e.target.files];
      e.target.value = ''; // the same file again is a new pick
      if (files.length) this.lipSync(files, atPlayhead);
    };
  }

  async loadVoices() {
    const { voices } = await this.deps.api.get('/voices');
    const select = $('speech-voice');
    for (const v of voices) {
      const option = document.createElement('option');
      option.value = v.language;
      option.textContent = `${v.language} — ${v.name}`;
      select.append(option);
    }
    select.value = voices.some((v) => v.language === 'en-us') ? 'en-us' : voices[0]?.language || '';
  }

  // After every state refresh: the sound when the track changed, the timeline's clips when the
  // clips did.
  async refresh() {
    const { api, sound, timeline } = this.deps;
    const stored = this.deps.clips();
    const key = JSON.stringify(stored.map((c) => [c.id, c.start, c.duration]));
    // The sound follows every revision that changed the track (new clips, a longer animation).
    const trackKey = `${key}@${this.deps.lastFrame()}`;
    if (trackKey !== this.trackKey) {
      this.trackKey = trackKey;
      sound.load(api, this.deps.revision(), stored.length > 0).catch((e) => this.deps.showError(e, 'Loading the sound'));
    }
    if (key === this.clipsKey) return;
    this.clipsKey = key;
    this.clips = stored.length ? (await api.get(api.sessionPath('/speech'))).clips : [];
    const fps = this.deps.fps();
    timeline.setClips(
      this.clips.map((c) => ({
        id: c.id,
        start: c.start,
        end: c.end,
        visemes: c.visemes.map((v) => ({ viseme: v.viseme, frame: v.frame, end: c.start + v.end * fps })),
      })),
    );
  }

  // A clip after the last one, or at the playhead (Shift). In Live, the rest of the text is
  // spoken now instead, and the box starts afresh.
  async #speak(atPlayhead) {
    if (this.deps.live?.active) {
      this.deps.live.flush();
      $('speech-text').value = '';
      return;
    }
    const text = $('speech-text').value.trim();
    if (!text) throw new Error('type something to say first');
    const body = { text, voice: $('speech-voice').value, rate: Number($('speech-rate').value), behaviour: behaviour() };
    if (atPlayhead) body.start = this.deps.frame();
    $('speak').disabled = true;
    try {
      const clip = await this.deps.mutate('POST', '/speech', body);
      this.deps.showAnimation(); // the view follows the animation (and its new clip) from now on
      await this.deps.refresh();
      const unknown = clip.unknown_marks?.length > 0;
      this.deps.message(speechAdded(text, clip), unknown ? 'warning' : 'info', unknown ? 12 : 4);
    } finally {
      $('speak').disabled = false;
    }
  }

  // A recording (aligned to the Say text when there is one, else recognised) or a timing file,
  // with or without its sound: the server's speech job, polled for its progress.
  async #lipSync(files, atPlayhead) {
    const timings = files.filter(isTimingFile);
    const sounds = files.filter((f) => !isTimingFile(f));
    if (timings.length > 1 || sounds.length > 1 || files.length > 2)
      throw new Error('pick one recording, one timing file, or one of each');
    const form = new FormData();
    if (sounds.length) form.append('audio', sounds[0], sounds[0].name);
    if (timings.length) form.append('cues', timings[0], timings[0].name);
    const transcript = $('speech-text').value.trim();
    if (transcript && !timings.length) form.append('transcript', transcript);
    form.append('voice', $('speech-voice').value);
    if (atPlayhead) form.append('start', String(this.deps.frame()));
    const { api } = this.deps;
    const button = $('speech-audio');
    const progress = $('speech-progress');
    button.disabled = true;
    progress.hidden = false;
    progress.value = 0;
    try {
      const job = await api.request('POST', api.sessionPath('/speech'), { body: form });
      await api.waitForJob(job.id, (status) => (progress.value = status.progress));
      const clip = await api.get(`/jobs/${job.id}/result`);
      this.deps.showAnimation();
      await this.deps.refresh();
      const how = { aligned: 'aligned to its transcript', recognised: 'recognised' }[clip.method] || clip.method;
      const name = (sounds[0] || timings[0]).name;
      this.deps.message(`Added ${name} (${how}): frames ${clip.start.toFixed(0)}–${clip.end.toFixed(0)}.`, 'info');
    } finally {
      button.disabled = false;
      setTimeout(() => (progress.hidden = true), 1000);
    }
  }

  async #remove() {
    const frame = this.deps.frame();
    const clip = this.clips.find((c) => frame >= c.start && frame <= c.end);
    if (!clip) throw new Error('put the playhead on a speech clip to remove it');
    await this.deps.mutate('DELETE', `/speech/${clip.id}`);
    await this.deps.refresh();
  }
}
