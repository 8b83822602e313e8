// The curve panel: the selected parameters' in-betweens as the server computes them
// (GET …/curves), their keys marked, and the playhead — the paper's Figures 7 and 13–15, live.
import uPlot from 'uplot';

export const kCurveColors = ['#e3a76f', '#7fb8d8', '#a5d17f', '#d884b5', '#e5d36b', '#9d8fe0', '#6fd1c4', '#e5746b'];

export class CurvePanel {
  constructor(container) {
    this.container = container;
    this.plot = null;
    this.data = null;
    this.frame = 0;
    new ResizeObserver(() => this.resize()).observe(container);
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
    this.setFrame(this.frame);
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
    this.names.forEach((name, i) => {
      g.strokeStyle = kCurveColors[i % kCurveColors.length];
      g.fillStyle = '#1d2024';
      g.lineWidth = 2 * ratio;
      for (const [frame, value] of this.data.keys[name] || []) {
        const x = u.valToPos(frame, 'x', true);
        const y = u.valToPos(value, 'y', true);
        g.beginPath();
        g.arc(x, y, 4 * ratio, 0, 2 * Math.PI);
        g.fill();
        g.stroke();
      }
    });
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
