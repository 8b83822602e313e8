// The timeline: frame ruler, key frames as diamonds, and the playhead. Click or drag on the
// ruler to scrub; drag a key to move it; click selects; double-click jumps to it. By keyboard it
// is a slider over the playhead: ←/→ step a frame, Home/End go to frame 0 and the last key, Page
// Up/Down select the previous and next key (and go to it), Shift+←/→ move the selected key a frame
// (Shift+Page Up/Down ten), Delete deletes it, Escape lets it go.

const kKeyRadius = 6;

export class Timeline {
  // callbacks: onScrub(frame), onSelect(frame|null), onMoveKey(from, to), onDeleteKey(frame)
  constructor(canvas, callbacks) {
    this.canvas = canvas;
    this.cb = callbacks;
    this.keys = [];
    this.clips = []; // speech: [{id, start, end, visemes: [{viseme, frame, end}]}] in frames
    this.frame = 0;
    this.selected = null;
    this.length = 50;
    this.drag = null;
    // The playhead is an element over the canvas, moved without redrawing it.
    this.playhead = document.createElement('div');
    this.playhead.className = 'playhead';
    canvas.parentElement.append(this.playhead);
    new ResizeObserver(() => this.draw()).observe(canvas);
    canvas.addEventListener('pointerdown', (e) => this.pointerDown(e));
    canvas.addEventListener('pointermove', (e) => this.pointerMove(e));
    canvas.addEventListener('pointerup', (e) => this.pointerUp(e));
    canvas.addEventListener('dblclick', (e) => {
      const key = this.keyAt(e.offsetX, e.offsetY);
      if (key !== null) this.cb.onScrub(key);
    });
    canvas.addEventListener('keydown', (e) => this.keyDown(e));
  }

  set(keys, frame, length) {
    this.keys = keys;
    this.frame = frame;
    this.length = Math.max(10, length);
    if (this.selected !== null && !keys.includes(this.selected)) this.selected = null;
    this.draw();
    this.describe();
  }

  // Speech clips drawn under the keys, each viseme a labelled cell.
  setClips(clips) {
    this.clips = clips;
    this.draw();
  }

  setFrame(frame) {
    this.frame = frame;
    this.playhead.style.transform = `translateX(${Math.round(this.xOf(frame)) - 1}px)`;
    this.describe();
  }

  // What a screen reader says of it: the playhead as its value, the keys and the selected one.
  describe() {
    const c = this.canvas;
    c.setAttribute('aria-valuemin', '0');
    c.setAttribute('aria-valuemax', String(this.length));
    c.setAttribute('aria-valuenow', String(this.frame));
    const keys = this.keys.length ? `key frames at ${this.keys.join(', ')}` : 'no key frames';
    const selected = this.selected !== null ? `; key ${this.selected} selected` : '';
    c.setAttribute('aria-valuetext', `frame ${this.frame}; ${keys}${selected}`);
  }

  select(frame) {
    this.selected = frame;
    this.cb.onSelect(frame);
    this.draw();
    this.describe();
  }

  get margin() {
    return 16;
  }
  xOf(frame) {
    const w = this.canvas.clientWidth - 2 * this.margin;
    return this.margin + (frame / this.length) * w;
  }
  frameOf(x) {
    const w = this.canvas.clientWidth - 2 * this.margin;
    return Math.round(Math.min(this.length, Math.max(0, ((x - this.margin) / w) * this.length)));
  }
  keyAt(x, y) {
    const keyY = this.canvas.clientHeight * 0.62;
    let best = null;
    for (const k of this.keys) {
      const d = Math.hypot(this.xOf(k) - x, keyY - y);
      if (d <= kKeyRadius + 3 && (best === null || d < Math.abs(this.xOf(best) - x))) best = k;
    }
    return best;
  }

  pointerDown(e) {
    this.canvas.focus();
    this.canvas.setPointerCapture(e.pointerId);
    const key = this.keyAt(e.offsetX, e.offsetY);
    if (key !== null) {
      this.select(key);
      this.drag = { key, to: key, moved: false };
    } else {
      this.drag = { scrub: true };
      this.cb.onScrub(this.frameOf(e.offsetX));
    }
  }
  pointerMove(e) {
    if (!this.drag) return;
    const f = this.frameOf(e.offsetX);
    if (this.drag.scrub) {
      if (f !== this.frame) this.cb.onScrub(f);
    } else if (f !== this.drag.to && !(this.keys.includes(f) && f !== this.drag.key)) {
      this.drag.to = f;
      this.drag.moved = true;
      this.draw();
    }
  }
  pointerUp() {
    const drag = this.drag;
    this.drag = null;
    if (drag && drag.moved && drag.to !== drag.key) {
      this.selected = drag.to;
      this.cb.onMoveKey(drag.key, drag.to);
    }
    this.draw();
  }
  keyDown(e) {
    const selected = this.selected;
    const shiftMove = { ArrowLeft: -1, ArrowRight: 1, PageDown: -10, PageUp: 10 }[e.key];
    if (e.shiftKey && shiftMove !== undefined && selected !== null) {
      const to = Math.max(0, selected + shiftMove);
      // A key cannot land on another; it stops where it is.
      if (to !== selected && !this.keys.includes(to)) {
        Promise.resolve(this.cb.onMoveKey(selected, to)).then(() => {
          if (this.keys.includes(to)) this.select(to);
        });
      }
    } else if (e.key === 'PageUp' || e.key === 'PageDown') {
      const from = selected ?? this.frame;
      const next =
        e.key === 'PageDown'
          ? this.keys.find((k) => k > from)
          : [...this.keys].reverse().find((k) => k < from);
      if (next !== undefined) {
        this.select(next);
        this.cb.onScrub(next);
      }
    } else if (e.key === 'Escape' && selected !== null) {
      this.select(null);
    } else if (e.key === 'ArrowLeft' || e.key === 'ArrowRight') {
      this.cb.onScrub(Math.max(0, this.frame + (e.key === 'ArrowLeft' ? -1 : 1)));
    } else if (e.key === 'Home') {
      this.cb.onScrub(0);
    } else if (e.key === 'End') {
      this.cb.onScrub(this.keys.length ? this.keys[this.keys.length - 1] : 0);
    } else if ((e.key === 'Delete' || e.key === 'Backspace') && this.selected !== null) {
      this.cb.onDeleteKey(this.selected);
    } else {
      return;
    }
    e.preventDefault();
    e.stopPropagation();
  }

  draw() {
    const c = this.canvas;
    const ratio = window.devicePixelRatio || 1;
    const w = c.clientWidth;
    const h = c.clientHeight;
    if (c.width !== Math.round(w * ratio) || c.height !== Math.round(h * ratio)) {
      c.width = Math.round(w * ratio);
      c.height = Math.round(h * ratio);
    }
    const g = c.getContext('2d');
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    g.clearRect(0, 0, w, h);
    g.fillStyle = '#1d2024';
    g.fillRect(0, 0, w, h);
    // Ruler: a tick per frame when they fit, labels every "nice" step.
    const pxPerFrame = (w - 2 * this.margin) / this.length;
    const labelStep = [1, 2, 5, 10, 20, 25, 50, 100, 200, 500, 1000].find((s) => s * pxPerFrame >= 40) || 1000;
    g.strokeStyle = '#3a4047';
    g.fillStyle = '#8d96a0';
    g.font = '10px system-ui, sans-serif';
    g.textAlign = 'center';
    for (let f = 0; f <= this.length; f++) {
      if (pxPerFrame < 4 && f % labelStep !== 0) continue;
      const x = Math.round(this.xOf(f)) + 0.5;
      const major = f % labelStep === 0;
      g.beginPath();
      g.moveTo(x, major ? 14 : 18);
      g.lineTo(x, 22);
      g.stroke();
      if (major) g.fillText(String(f), x, 11);
    }
    // Speech clips: a band along the bottom, one cell per viseme, labelled where they fit.
    const bandTop = h - 20;
    for (const clip of this.clips) {
      const x0 = this.xOf(clip.start);
      const x1 = this.xOf(clip.end);
      g.fillStyle = '#2d4a5e';
      g.fillRect(x0, bandTop, Math.max(1, x1 - x0), 18);
      g.font = '9px system-ui, sans-serif';
      for (const v of clip.visemes) {
        const a = this.xOf(v.frame);
        const b = this.xOf(v.end);
        g.strokeStyle = '#1d2024';
        g.beginPath();
        g.moveTo(Math.round(a) + 0.5, bandTop);
        g.lineTo(Math.round(a) + 0.5, bandTop + 18);
        g.stroke();
        if (v.viseme !== 'sil' && b - a >= g.measureText(v.viseme).width + 2) {
          g.fillStyle = '#d6e6f2';
          g.fillText(v.viseme, (a + b) / 2, bandTop + 13);
        }
      }
    }
    // Keys.
    const keyY = this.clips.length ? h * 0.45 : h * 0.62;
    const shown = this.keys.map((k) => (this.drag && this.drag.key === k ? this.drag.to : k));
    shown.forEach((k, i) => {
      const x = this.xOf(k);
      const selected = this.keys[i] === this.selected;
      g.fillStyle = selected ? '#e3a76f' : '#c9ced4';
      g.strokeStyle = selected ? '#fff' : '#1d2024';
      g.beginPath();
      g.moveTo(x, keyY - kKeyRadius);
      g.lineTo(x + kKeyRadius, keyY);
      g.lineTo(x, keyY + kKeyRadius);
      g.lineTo(x - kKeyRadius, keyY);
      g.closePath();
      g.fill();
      g.stroke();
    });
    this.setFrame(this.frame);
  }
}
