// The curve panel: which parameters are plotted, and their curves and keys from the server.
import { kCurveColors } from './curves.js';
import { guarded } from './messages.js';
import { mutate, refreshState } from './session.js';
import { $, api, curves, state, viewLength } from './state.js';

// A key dragged in the curve panel, or its tangent handle: one PUT of that key (one undo step),
// in the parameter's own units. The key keeps everything else it holds.
curves.onEdit = guarded('Editing the curve', async ({ name, frame, to, slope }) => {
  const key = state.session.animation.keyframes.find((k) => k.frame === frame);
  if (!key) return;
  const { min, span } = state.curveUnits[name];
  const body = { parameters: { ...key.parameters } };
  if (to) {
    body.parameters[name] = min + to.value * span;
    if (to.frame !== frame) body.frame = to.frame;
  } else {
    body.tangents = { ...(key.tangents ?? {}), [name]: slope * span };
  }
  await mutate('PUT', `/keyframes/${frame}`, body);
  await refreshState();
});

export function buildCurveChoice() {
  const box = $('curve-choice');
  box.replaceChildren();
  const speaker = Object.assign(document.createElement('button'), {
    id: 'plot-speaker',
    textContent: 'Plot the speaker',
    title: "Plot what the speaker's face moves: the brows, the head's nod, turn and tilt, the gaze and the lids",
  });
  speaker.onclick = plotSpeaker;
  box.append(speaker);
  for (const p of state.model.parameters) {
    const label = document.createElement('label');
    const input = Object.assign(document.createElement('input'), { type: 'checkbox', value: p.name });
    input.checked = state.plotted.has(p.name);
    const swatch = Object.assign(document.createElement('span'), { className: 'swatch' });
    input.onchange = () => {
      if (input.checked) state.plotted.add(p.name);
      else state.plotted.delete(p.name);
      scheduleCurves();
    };
    label.append(input, swatch, document.createTextNode(p.label));
    label.dataset.curve = p.name;
    box.append(label);
  }
}

// What the speaker's face moves (docs/speech.md): "Plot the speaker" plots these.
const kSpeakerParameters = ['eyebrow', 'xangle', 'yangle', 'zangle', 'gazewidth', 'eyelid'];
function plotSpeaker() {
  const known = new Set(state.model.parameters.map((p) => p.name));
  state.plotted = new Set(kSpeakerParameters.filter((n) => known.has(n)));
  scheduleCurves();
}

let curveTimer = null;
export function scheduleCurves() {
  clearTimeout(curveTimer);
  curveTimer = setTimeout(guarded('Plotting the curves', drawCurves), 120);
}
async function drawCurves() {
  const names = state.model.parameters.map((p) => p.name).filter((n) => state.plotted.has(n));
  const labels = Object.fromEntries(state.model.parameters.map((p) => [p.name, p.label]));
  const order = names;
  document.querySelectorAll('#curve-choice label').forEach((label) => {
    const i = order.indexOf(label.dataset.curve);
    label.classList.toggle('on', i >= 0);
    label.querySelector('input').checked = i >= 0;
    label.querySelector('.swatch').style.background = i >= 0 ? kCurveColors[i % kCurveColors.length] : 'transparent';
  });
  if (names.length === 0) return;
  const to = viewLength();
  const step = Math.max(0.25, to / 800);
  const data = await api.get(
    api.sessionPath(`/curves?parameters=${names.join(',')}&from=0&to=${to}&step=${step}`),
  );
  // Parameters of one range are plotted in their units; a mix of ranges as fractions of each
  // one's range, so that a 0..1 smile is not flattened beside a 0..25° jaw.
  const plotted = state.model.parameters.filter((p) => state.plotted.has(p.name));
  const sameRange = plotted.every((p) => p.min === plotted[0].min && p.max === plotted[0].max);
  state.curveUnits = {};
  for (const p of plotted) state.curveUnits[p.name] = sameRange ? { min: 0, span: 1 } : { min: p.min, span: p.max - p.min };
  if (!sameRange) {
    for (const p of plotted) {
      const scale = (v) => (v - p.min) / (p.max - p.min);
      data.curves[p.name] = data.curves[p.name].map(scale);
      data.keys[p.name] = data.keys[p.name].map(([f, v]) => [f, scale(v)]);
      data.tangents[p.name] = (data.tangents?.[p.name] ?? []).map((m) => m / (p.max - p.min));
    }
  }
  const range = sameRange ? [plotted[0].min, plotted[0].max] : [0, 1];
  curves.set(data, names, labels, range, sameRange ? plotted[0].unit || '' : 'fraction of each range');
  curves.setFrame(state.frame);
}
