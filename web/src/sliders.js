// lil-gui's slider tracks as ARIA sliders (https://www.w3.org/WAI/ARIA/apg/patterns/slider/):
// each track takes focus and has role, name, value and range; ←/↓ and →/↑ step it, Page Up/Down
// step it a tenth of its range, Home/End go to its ends. Each key press is one edit (one undo
// step), as one drag is. The number box beside it still takes typed values.

// The value shown to assistive technology: its number as the box shows it, with the unit.
function valueText(controller, unit) {
  const v = controller.getValue();
  const shown = controller._decimals === undefined ? String(v) : v.toFixed(controller._decimals);
  return unit ? `${shown} ${unit}` : shown;
}

export function makeAccessible(controller, { unit = '' } = {}) {
  const track = controller.$slider;
  if (!track || track.getAttribute('role') === 'slider') return;
  track.setAttribute('role', 'slider');
  track.tabIndex = 0;
  track.setAttribute('aria-labelledby', controller.$name.id);
  track.setAttribute('aria-valuemin', String(controller._min));
  track.setAttribute('aria-valuemax', String(controller._max));
  const show = () => {
    track.setAttribute('aria-valuenow', String(controller.getValue()));
    track.setAttribute('aria-valuetext', valueText(controller, unit));
  };
  // Every way the value changes (a drag, the box, the session's state) goes through updateDisplay.
  const update = controller.updateDisplay.bind(controller);
  controller.updateDisplay = () => {
    update();
    show();
    return controller;
  };
  show();
  track.addEventListener('keydown', (e) => {
    const min = controller._min;
    const max = controller._max;
    const step = controller._step || (max - min) / 100;
    const page = Math.max(step, (max - min) / 10);
    const value = controller.getValue();
    const to = {
      ArrowRight: value + step,
      ArrowUp: value + step,
      ArrowLeft: value - step,
      ArrowDown: value - step,
      PageUp: value + page,
      PageDown: value - page,
      Home: min,
      End: max,
    }[e.key];
    if (to === undefined) return;
    e.preventDefault();
    e.stopPropagation(); // the editor's own keys (←/→ step the playhead, Home the camera) wait
    const snapped = Math.round((to - min) / step) * step + min;
    const next = Math.min(max, Math.max(min, Number(snapped.toFixed(6))));
    if (next === value) return;
    controller.setValue(next);
    controller._callOnFinishChange();
  });
}
