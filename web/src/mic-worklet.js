// The microphone's samples, handed from the audio thread to the page a render quantum (128
// frames) at a time; web/src/live.js gathers them into the live channel's 20 ms chunks.
class MicTap extends AudioWorkletProcessor {
  process(inputs) {
    const channel = inputs[0] && inputs[0][0];
    if (channel) this.port.postMessage(channel.slice(0));
    return true;
  }
}
registerProcessor('mien-mic-tap', MicTap);
