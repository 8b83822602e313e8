// The curve panel: the selected parameters' in-betweens as the server computes them
// (GET …/curves), their keys marked, and the playhead — the paper's Figures 7 and 13–15, live.
// A key is dragged to another value and frame; the key last touched shows its tangent handles
// where the interpolation has tangents (cardinal, cardinal-hold, monotone), and dragging one sets
// the slope the curve leaves the key at. Each drag is one edit, reported to `onEdit` on release.
import uPlot from 'uplot';

const kHandleLength = 36; // CSS px, each side of the key
const kHitRadius = 7; // CSS px

export const kCurveColors = ['#e3a76f', '#7fb8d8', '#a5d17f', '#d884b5', '#e5d36b', '#9d8fe0', '#6fd1c4', '#e5746b'];

export class CurvePanel {
  // onEdit({ name, frame, to: { frame, value } }) for a key moved, ({ name, frame, slope }) for
  // a tangent set; values and slopes in the plotted units.
  constructor(container) {
    this.container = container;
    this.plot = null;
    this.data = null;
    this.frame = 0;
    this.active = null; // { name, frame }: the key whose handles show
    this.drag = null;
    this.onEdit = () => {};
    new ResizeObserver(() => this.resize()).observe(container);
    // By keyboard: ←/→ choose a key of the plotted curves, ↑/↓ move its value a hundredth of
    // the range, Shift+↑/↓ tilt its tangent as much per frame, Shift+←/→ move it a frame.
    container.tabIndex = 0;
    container.setAttribute('role', 'application');
    container.setAttribute('aria-roledescription', 'curve editor');
    container.setAttribute('aria-keyshortcuts', 'ArrowLeft ArrowRight ArrowUp ArrowDown Shift+ArrowUp Shift+ArrowDown');
    container.addEventListener('keydown', (e) => this.keyDown(e));
    this.describe();
  }

  describe() {
    const m = this.plot ? this.activeMarker() ?? this.markers().find((k) => this.active && k.name === this.active.name && k.frame === this.active.frame) : null;
    const what = m
      ? `key at frame ${m.frame} of ${m.name}, value ${m.value.toFixed(3)}${m.slope === null ? '' : `, slope ${m.slope.toFixed(3)} per frame`}`
      : 'no key chosen: ← and → choose one';
    this.container.setAttribute('aria-label', `Curves: ${what}. ↑/↓ value, Shift+↑/↓ tangent, Shift+←/→ frame`);
  }

  keyDown(e) {
    if (!this.plot) return;
    const all = this.markers();
    if (all.length === 0) return;
    const order = [...all].sort((a, b) => a.frame - b.frame || a.i - b.i);
    let index = this.active ? order.findIndex((m) => m.name === this.active.name && m.frame === this.active.frame) : -1;
    const m = index >= 0 ? order[index] : null;
    const step = (this.range[1] - this.range[0]) / 100;
    if ((e.key === 'ArrowLeft' || e.key === 'ArrowRight') && !e.shiftKey) {
      index = index < 0 ? 0 : (index + (e.key === 'ArrowRight' ? 1 : order.length - 1)) % order.length;
      this.active = { name: order[index].name, frame: order[index].frame };
    } else if (m && (e.key === 'ArrowUp' || e.key === 'ArrowDown')) {
      const sign = e.key === 'ArrowUp' ? 1 : -1;
      if (e.shiftKey) {
        if (m.slope === null) return;
        this.onEdit({ name: m.name, frame: m.frame, slope: m.slope + sign * step });
      } else {
        const value = Math.min(this.range[1], Math.max(this.range[0], m.value + sign * step));
        this.onEdit({ name: m.name, frame: m.frame, to: { frame: m.frame, value } });
      }
    } else if (m && e.shiftKey && (e.key === 'ArrowLeft' || e.key === 'ArrowRight')) {
      const frame = Math.max(0, m.frame + (e.key === 'ArrowRight' ? 1 : -1));
      this.active = { name: m.name, frame };
      this.onEdit({ name: m.name, frame: m.frame, to: { frame, value: m.value } });
    } else {
      return;
    }
    e.preventDefault();
    e.stopPropagation();
    this.plot.redraw(false, false);
    this.describe();
  }

  // curves: the /curves answer; names: the plotted parameters in order; labels: name → label;
  // range: the y axis's [min, max]; unit: its label.
  set(curves, names, labels, range, unit) {
    this.data = curves;
    this.names = names;
    const series = [{ label: 'frame' }].concat(
      names.map((n, i) => ({
        label: labels[n] || n,
        stroke: kCurveColors[i % kCurveColors.length],
        width: 2,
        points: { show: false },
      })),
    );
    const data = [curves.frames].concat(names.map((n) => curves.curves[n]));
    if (this.plot) this.plot.destroy();
    const { width, height } = this.size();
    this.plot = new uPlot(
      {
        width,
        height,
        series,
        legend: { show: false },
        cursor: { show: true, drag: { x: false, y: false } },
        scales: { x: { time: false }, y: { range: () => range } },
        axes: [
          { stroke: '#8d96a0', grid: { stroke: '#30353b' }, ticks: { stroke: '#3a4047' } },
          {
            stroke: '#8d96a0',
            grid: { stroke: '#30353b' },
            ticks: { stroke: '#3a4047' },
            size: 56,
            label: unit,
            labelSize: 14,
            labelFont: '11px system-ui, sans-serif',
          },
        ],
        hooks: { draw: [(u) => this.decorate(u)] },
      },
      data,
      this.container,
    );
    this.playhead = document.createElement('div');
    this.playhead.className = 'playhead';
    this.plot.over.append(this.playhead);
    this.range = range;
    this.describe();
    const over = this.plot.over;
    over.addEventListener('pointerdown', (e) => this.pointerDown(e));
    over.addEventListener('pointermove', (e) => this.pointerMove(e));
    over.addEventListener('pointerup', (e) => this.pointerUp(e));
    this.setFrame(this.frame);
  }

  // The keys of the plotted curves, in CSS px over the plot, with each one's slope (null: the
  // interpolation has no tangents).
  markers() {
    const u = this.plot;
    const out = [];
    this.names.forEach((name, i) => {
      const slopes = this.data.tangents?.[name] ?? [];
      (this.data.keys[name] || []).forEach(([frame, value], k) => {
        out.push({ name, i, frame, value, slope: slopes.length ? slopes[k] : null, x: u.valToPos(frame, 'x'), y: u.valToPos(value, 'y') });
      });
    });
    return out;
  }
  // The two ends of a key's handles, in CSS px: along the slope, kHandleLength either side.
  handleEnds(m) {
    const u = this.plot;
    const perFrame = u.valToPos(1, 'x') - u.valToPos(0, 'x');
    const perValue = u.valToPos(0, 'y') - u.valToPos(1, 'y');
    const dx = perFrame;
    const dy = -m.slope * perValue;
    const length = Math.hypot(dx, dy) || 1;
    const ux = (dx / length) * kHandleLength;
    const uy = (dy / length) * kHandleLength;
    return [
      { x: m.x - ux, y: m.y - uy },
      { x: m.x + ux, y: m.y + uy },
    ];
  }
  activeMarker() {
    if (!this.active) return null;
    return this.markers().find((m) => m.name === this.active.name && m.frame === this.active.frame && m.slope !== null) ?? null;
  }

  // The pointer in CSS px over the plotting area.
  at(e) {
    const r = this.plot.over.getBoundingClientRect();
    return { x: e.clientX - r.left, y: e.clientY - r.top };
  }

  pointerDown(e) {
    const p = this.at(e);
    const near = (q) => Math.hypot(q.x - p.x, q.y - p.y) <= kHitRadius;
    const active = this.activeMarker();
    const handle = active ? this.handleEnds(active).findIndex(near) : -1;
    if (handle >= 0) {
      this.drag = { kind: 'handle', marker: active, slope: active.slope };
    } else {
      const marker = this.markers().find(near);
      if (!marker) return;
      this.active = { name: marker.name, frame: marker.frame };
      this.drag = { kind: 'key', marker, frame: marker.frame, value: marker.value, moved: false };
    }
    e.preventDefault();
    e.stopPropagation();
    this.plot.over.setPointerCapture(e.pointerId);
    this.plot.redraw(false, false);
  }
  pointerMove(e) {
    const d = this.drag;
    if (!d) return;
    const u = this.plot;
    const m = d.marker;
    const p = this.at(e);
    if (d.kind === 'key') {
      const [low, high] = this.range;
      // A drag within a few pixels of the key's row or column keeps its value or its frame.
      d.frame = Math.abs(p.x - m.x) < kHitRadius ? m.frame : Math.max(0, Math.round(u.posToVal(p.x, 'x')));
      d.value = Math.abs(p.y - m.y) < kHitRadius ? m.value : Math.min(high, Math.max(low, u.posToVal(p.y, 'y')));
      d.moved = d.moved || Math.hypot(p.x - m.x, p.y - m.y) > 3;
    } else {
      const perFrame = u.valToPos(1, 'x') - u.valToPos(0, 'x');
      const perValue = u.valToPos(0, 'y') - u.valToPos(1, 'y');
      let dx = (p.x - m.x) / perFrame;
      const dy = -(p.y - m.y) / perValue;
      if (Math.abs(dx) < 1e-3) dx = dx < 0 ? -1e-3 : 1e-3; // upright: the steepest slope allowed
      const most = this.range[1] - this.range[0];
      d.slope = Math.min(most, Math.max(-most, dy / dx));
    }
    u.redraw(false, false);
  }
  pointerUp() {
    const d = this.drag;
    this.drag = null;
    if (!d) return;
    const m = d.marker;
    if (d.kind === 'key' && d.moved && (d.frame !== m.frame || d.value !== m.value)) {
      this.active = { name: m.name, frame: d.frame };
      this.onEdit({ name: m.name, frame: m.frame, to: { frame: d.frame, value: d.value } });
    } else if (d.kind === 'handle' && d.slope !== m.slope) {
      this.onEdit({ name: m.name, frame: m.frame, slope: d.slope });
    }
    this.plot.redraw(false, false);
  }

  // The playhead is an element over the plot, moved without redrawing the curves (playback
  // moves it every frame).
  setFrame(frame) {
    this.frame = frame;
    if (!this.plot) return;
    const x = this.plot.valToPos(frame, 'x');
    this.playhead.style.transform = `translateX(${Math.round(x)}px)`;
  }

  // Key markers: hollow circles at each key of each plotted curve; and the playhead placed
  // again, now that the scales are laid out.
  decorate(u) {
    if (this.playhead) this.playhead.style.transform = `translateX(${Math.round(u.valToPos(this.frame, 'x'))}px)`;
    const g = u.ctx;
    const ratio = window.devicePixelRatio || 1;
    g.save();
    // Canvas px are CSS px times the ratio, from the plotting area's corner.
    const left = u.bbox.left;
    const top = u.bbox.top;
    const toCanvas = (p) => ({ x: left + p.x * ratio, y: top + p.y * ratio });
    const d = this.drag;
    for (const marker of this.markers()) {
      let m = marker;
      const dragged = d && d.marker.name === m.name && d.marker.frame === m.frame;
      if (dragged && d.kind === 'key') m = { ...m, frame: d.frame, value: d.value, x: u.valToPos(d.frame, 'x'), y: u.valToPos(d.value, 'y') };
      if (dragged && d.kind === 'handle') m = { ...m, slope: d.slope };
      const colour = kCurveColors[m.i % kCurveColors.length];
      const isActive = this.active && this.active.name === m.name && this.active.frame === marker.frame;
      if (isActive && m.slope !== null && !(dragged && d.kind === 'key')) {
        const [a, b] = this.handleEnds(m).map(toCanvas);
        g.strokeStyle = '#c9ced4';
        g.lineWidth = 1.5 * ratio;
        g.beginPath();
        g.moveTo(a.x, a.y);
        g.lineTo(b.x, b.y);
        g.stroke();
        g.fillStyle = '#c9ced4';
        for (const end of [a, b]) {
          g.beginPath();
          g.arc(end.x, end.y, 3.5 * ratio, 0, 2 * Math.PI);
          g.fill();
        }
      }
      const at = toCanvas(m);
      g.strokeStyle = colour;
      g.fillStyle = isActive ? colour : '#1d2024';
      g.lineWidth = 2 * ratio;
      g.beginPath();
      g.arc(at.x, at.y, 4 * ratio, 0, 2 * Math.PI);
      g.fill();
      g.stroke();
    }
    g.restore();
  }

  size() {
    return { width: Math.max(100, this.container.clientWidth), height: Math.max(80, this.container.clientHeight) };
  }

  resize() {
    if (!this.plot) return;
    this.plot.setSize(this.size());
    this.setFrame(this.frame);
  }
}
