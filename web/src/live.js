// The Live mode: the session's live channel (docs/live.md). What is typed in Say is spoken clause
// by clause while it is typed (Enter speaks the rest); the microphone is lip-synced as it is
// heard; Stop interrupts. The face is the server's: each frame's vertices (VTX1) go to the view
// as they come, and the speech's audio chunks are played at their time on the stream's clock.

const kChunkSeconds = 0.02; // the microphone's chunks
const kPlayLead = 0.05; // audio plays this long after its stream time reaches the page

export class LiveMode {
  // deps: { api, viewport, voice() → the voice, rate() → words per minute, behaviour() → the
  //         speaker's face {enabled, amount}, onChange(active),
  //         message(text, kind), showError(e, what) }
  constructor(deps) {
    this.deps = deps;
    this.socket = null;
    this.audio = null; // the AudioContext, made on the click that starts Live
    this.sources = [];
    this.mic = null; // {stream, node, rate, sent, pending}
    this.sentText = ''; // what of the Say box has gone to the server
    // What the e2e tests and a curious user read (window.mien.stats.live).
    this.stats = { frames: 0, utterances: 0, visemes: 0, listening: 0, heard: 0, interrupted: 0, jaw: [], delays: [] };
  }

  get active() {
    return this.socket !== null && this.socket.readyState === WebSocket.OPEN;
  }

  async start() {
    const { api } = this.deps;
    this.audio = this.audio || new AudioContext();
    await this.audio.resume();
    const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
    const url = `${scheme}://${location.host}/api/v1/sessions/${api.session.id}/live`;
    // Browsers cannot set headers on a WebSocket: the token goes as a second subprotocol.
    const socket = new WebSocket(url, ['mien.live.v1', `bearer.${api.session.token}`]);
    socket.binaryType = 'arraybuffer';
    this.socket = socket;
    await new Promise((resolve, reject) => {
      socket.onmessage = (e) => {
        const m = JSON.parse(e.data);
        if (m.type !== 'ready') return;
        this.ready = m;
        this.clock = this.audio.currentTime + kPlayLead; // the audio clock at stream time 0
        resolve();
      };
      socket.onerror = () => reject(new Error('the live channel could not be opened'));
      socket.onclose = (e) => reject(new Error(`the live channel closed (${e.code} ${e.reason || ''})`));
    });
    socket.onmessage = (e) => this.#receive(e.data);
    socket.onclose = (e) => this.#closed(e);
    this.#send({
      type: 'configure',
      voice: this.deps.voice(),
      rate: this.deps.rate(),
      behaviour: this.deps.behaviour(),
      outputs: ['parameters', 'vertices'],
    });
    this.sentText = '';
    this.deps.onChange(true);
  }

  // The speaker's face changed in the speech row: what is said from now on follows it.
  configureBehaviour(behaviour) {
    if (this.active) this.#send({ type: 'configure', behaviour });
  }

  stop() {
    this.stopMic();
    if (this.socket) this.socket.close(1000, 'the editor left Live');
    this.#silence();
    this.socket = null;
    this.deps.onChange(false);
  }

  // The Say box as it is now: what was added since is sent; text edited before that point
  // cannot be unsaid, so it is taken as the new start.
  typed(value) {
    if (!this.active) return;
    if (value.startsWith(this.sentText)) {
      const added = value.slice(this.sentText.length);
      if (added) this.#send({ type: 'text', text: added });
    }
    this.sentText = value;
  }

  // Enter: speak the rest, and start a fresh line.
  flush() {
    if (!this.active) return;
    this.#send({ type: 'flush' });
    this.sentText = '';
  }

  interrupt() {
    if (this.active) this.#send({ type: 'interrupt' });
    this.#silence();
  }

  async startMic() {
    if (!this.active || this.mic) return;
    const stream = await navigator.mediaDevices.getUserMedia({ audio: { channelCount: 1 } });
    await this.audio.audioWorklet.addModule(new URL('./mic-worklet.js', import.meta.url));
    const source = this.audio.createMediaStreamSource(stream);
    const node = new AudioWorkletNode(this.audio, 'mien-mic-tap');
    const mute = this.audio.createGain();
    mute.gain.value = 0; // (the tap is pulled only when it leads to the speakers)
    source.connect(node).connect(mute).connect(this.audio.destination);
    const rate = this.audio.sampleRate;
    const mic = { stream, node, source, mute, rate, step: Math.round(rate * kChunkSeconds), sent: 0, pending: [], sentAt: [] };
    node.port.onmessage = (e) => this.#micSamples(mic, e.data);
    this.mic = mic;
  }

  stopMic() {
    const mic = this.mic;
    if (!mic) return;
    this.mic = null;
    mic.node.port.onmessage = null;
    mic.source.disconnect();
    mic.node.disconnect();
    mic.mute.disconnect();
    for (const track of mic.stream.getTracks()) track.stop();
    if (this.active) this.#send({ type: 'flush' });
  }

  // ---- the channel -------------------------------------------------------------------------

  #send(message) {
    if (this.active) this.socket.send(typeof message === 'string' || message instanceof ArrayBuffer ? message : JSON.stringify(message));
  }

  #micSamples(mic, block) {
    mic.pending.push(block);
    let held = mic.pending.reduce((n, b) => n + b.length, 0);
    while (held >= mic.step) {
      // 20 ms of samples as a PCM1 chunk: "PCM1", float64 t, uint32 rate, int16 samples.
      const chunk = new ArrayBuffer(16 + mic.step * 2);
      const view = new DataView(chunk);
      [0x50, 0x43, 0x4d, 0x31].forEach((b, i) => view.setUint8(i, b));
      view.setFloat64(4, mic.sent / mic.rate, true);
      view.setUint32(12, mic.rate, true);
      let at = 0;
      while (at < mic.step) {
        const block = mic.pending[0];
        const take = Math.min(block.length, mic.step - at);
        for (let i = 0; i < take; i++) view.setInt16(16 + (at + i) * 2, Math.max(-1, Math.min(1, block[i])) * 32767, true);
        at += take;
        if (take === block.length) mic.pending.shift();
        else mic.pending[0] = block.subarray(take);
      }
      this.#send(chunk);
      mic.sentAt.push(performance.now());
      if (mic.sentAt.length > 30000) mic.sentAt.splice(0, 15000), (mic.dropped = (mic.dropped || 0) + 15000);
      mic.sent += mic.step;
      held -= mic.step;
    }
  }

  #receive(data) {
    if (data instanceof ArrayBuffer) return this.#binary(data);
    const m = JSON.parse(data);
    const s = this.stats;
    switch (m.type) {
      case 'frame':
        s.frames += 1;
        if (m.parameters) s.jaw.push([performance.now(), m.parameters.jawangle]);
        if (s.jaw.length > 2000) s.jaw.splice(0, 1000);
        break;
      case 'utterance':
        s.utterances += 1;
        break;
      case 'listening':
        s.listening += 1;
        this.listeningStart = m.start;
        break;
      case 'heard':
        s.heard += 1;
        break;
      case 'viseme':
        s.visemes += 1;
        // The microphone's sound → the event that shows it, for the e2e tests' latency.
        if (this.mic && m.utterance.startsWith('a') && m.viseme !== 'sil') {
          const k = Math.floor((m.t - this.listeningStart) / kChunkSeconds) - (this.mic.dropped || 0);
          const sent = this.mic.sentAt[k];
          if (sent !== undefined) s.delays.push(performance.now() - sent);
        }
        break;
      case 'interrupted':
        s.interrupted += 1;
        this.#silence();
        break;
      case 'error':
        this.deps.message(`Live: ${m.message}`, 'error');
        break;
      default:
        break;
    }
  }

  #binary(buffer) {
    const view = new DataView(buffer);
    const magic = String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
    const t = view.getFloat64(4, true);
    if (magic === 'PCM1') {
      const rate = view.getUint32(12, true);
      const samples = new Int16Array(buffer, 16, (buffer.byteLength - 16) / 2);
      const sound = this.audio.createBuffer(1, samples.length, rate);
      const channel = sound.getChannelData(0);
      for (let i = 0; i < samples.length; i++) channel[i] = samples[i] / 32768;
      const source = this.audio.createBufferSource();
      source.buffer = sound;
      source.connect(this.audio.destination);
      source.start(Math.max(this.audio.currentTime, this.clock + t));
      source.onended = () => (this.sources = this.sources.filter((x) => x !== source));
      this.sources.push(source);
    } else if (magic === 'VTX1') {
      // Quantised positions (uint16 in a box) and normals (int8), as the view's f32 buffer.
      const n = view.getUint32(12, true);
      const origin = [0, 1, 2].map((a) => view.getFloat32(16 + a * 4, true));
      const step = [0, 1, 2].map((a) => view.getFloat32(28 + a * 4, true));
      const q = new Uint16Array(buffer.slice(40, 40 + n * 6));
      const normals = new Int8Array(buffer, 40 + n * 6, n * 3);
      const floats = new Float32Array(n * 6);
      for (let i = 0; i < n * 3; i++) {
        floats[i] = origin[i % 3] + q[i] * step[i % 3];
        floats[n * 3 + i] = normals[i] / 127;
      }
      this.deps.viewport.setVertices(floats.buffer);
    }
  }

  #silence() {
    for (const source of this.sources) source.stop();
    this.sources = [];
  }

  #closed(e) {
    const wasOurs = this.socket === null;
    this.stopMic();
    this.#silence();
    this.socket = null;
    this.deps.onChange(false);
    if (!wasOurs && e.code !== 1000) this.deps.message(`The live channel closed: ${e.reason || e.code}.`, 'error');
  }
}
