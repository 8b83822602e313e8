// Shared parts of the editor's end-to-end tests: a real `mien serve` on a free loopback port,
// Debian's Chromium driven by playwright-core, and helpers that read the canvas and the server.
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { after, before } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
export const root = resolve(here, '../..');
export const artifacts = resolve(process.env.MIEN_E2E_ARTIFACTS || join(root, 'test-artifacts/e2e'));

export async function startServer() {
  const mien = process.env.MIEN_BIN || join(root, 'build/bin/mien');
  const data = mkdtempSync(join(tmpdir(), 'mien-e2e-'));
  // MIEN_E2E_WEB: another copy of web/ (an older commit's, to tell the editor's faults from the browser's).
  const child = spawn(mien, ['serve', '--port', '0', '--data', data, '--web', process.env.MIEN_E2E_WEB || join(root, 'web')], {
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  const base = await new Promise((resolveBase, reject) => {
    let log = '';
    const timer = setTimeout(() => reject(new Error(`mien serve did not start:\n${log}`)), 15000);
    child.stderr.on('data', (chunk) => {
      log += chunk;
      const m = /listening on (http:\/\/[0-9.]+:\d+)/.exec(log);
      if (m) {
        clearTimeout(timer);
        resolveBase(m[1]);
      }
    });
    child.on('exit', (code) => reject(new Error(`mien serve exited with ${code}:\n${log}`)));
  });
  child.stdout.resume(); // keep draining the request log (stdout) and messages (stderr)
  child.stderr.on('data', (chunk) => {
    if (process.env.MIEN_E2E_VERBOSE) process.stderr.write(chunk);
  });
  return {
    base,
    async stop() {
      child.kill('SIGTERM');
      await new Promise((r) => child.once('exit', r));
      rmSync(data, { recursive: true, force: true });
    },
  };
}

// `extra`: more of Chromium's switches (the live suite's fake microphone).
export async function launchBrowser(extra = []) {
  return chromium.launch({
    executablePath: process.env.MIEN_CHROMIUM || '/usr/bin/chromium',
    args: [
      '--no-sandbox',
      '--disable-dev-shm-usage',
      '--disable-background-networking',
      '--disable-extensions',
      // WebGL without a GPU: ANGLE on SwiftShader.
      '--use-gl=angle',
      '--use-angle=swiftshader',
      '--enable-unsafe-swiftshader',
      // Web Audio plays without a click first (the tests click, but not always before sound).
      '--autoplay-policy=no-user-gesture-required',
      ...extra,
    ],
  });
}

// A page on the editor whose console errors, page errors and failed requests are collected in
// `problems` (a test asserts it is empty). `expected` filters problems a test provokes on purpose.
export async function openEditor(context, base, { viewport } = {}) {
  const page = await context.newPage();
  if (viewport) await page.setViewportSize(viewport);
  page.problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error' || m.type() === 'warning') page.problems.push(`console ${m.type()}: ${m.text()}`);
  });
  page.on('pageerror', (e) => page.problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => {
    // A stream closed by the page itself (the event stream on unload) is not a failure.
    if (!r.url().endsWith('/events')) page.problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`);
  });
  await page.goto(base + '/');
  await page.waitForSelector('body[data-ready=true]', { timeout: 30000 });
  return page;
}

export function shot(page, name) {
  mkdirSync(artifacts, { recursive: true });
  return page.screenshot({ path: join(artifacts, `${name}.png`) });
}

// The session this page works on, and a fetch on it from the test (as a REST client would).
export async function sessionOf(page) {
  return page.evaluate(() => JSON.parse(localStorage.getItem('mien.session')));
}
export async function serverGet(base, session, path) {
  const r = await fetch(`${base}/api/v1/sessions/${session.id}${path}`, {
    headers: { Authorization: `Bearer ${session.token}` },
  });
  if (!r.ok) throw new Error(`GET ${path}: ${r.status} ${await r.text()}`);
  return r.json();
}

// Polls `probe` until it returns a truthy value (or throws after `ms`).
export async function until(probe, { ms = 10000, what = 'the condition' } = {}) {
  const end = Date.now() + ms;
  let last;
  for (;;) {
    try {
      last = await probe();
      if (last) return last;
    } catch (e) {
      last = e;
    }
    if (Date.now() > end) throw new Error(`timed out waiting for ${what} (last: ${last})`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

// A 48×48 grey-level thumbnail of a canvas, for comparing what two moments show.
// The canvas scaled to size × size grey levels (48 by default: enough to see that it changed).
export async function canvasThumb(page, selector, size = 48) {
  return page.evaluate(
    ([sel, n]) => {
      const source = document.querySelector(sel);
      const c = document.createElement('canvas');
      c.width = n;
      c.height = n;
      const g = c.getContext('2d');
      g.drawImage(source, 0, 0, n, n);
      const d = g.getImageData(0, 0, n, n).data;
      const out = [];
      for (let i = 0; i < d.length; i += 4) out.push(Math.round((d[i] + d[i + 1] + d[i + 2]) / 3));
      return out;
    },
    [selector, size],
  );
}
export function thumbDifference(a, b) {
  let changed = 0;
  for (let i = 0; i < a.length; i++) if (Math.abs(a[i] - b[i]) > 8) changed++;
  return changed;
}
export const viewCanvas = '#webgl-view canvas';
export const curveCanvas = '#curve-plot canvas';

// Drags a lil-gui slider (by its parameter's data attribute) from `from` to `to` (0..1 of its width).
export async function dragSlider(page, selector, from, to) {
  const slider = page.locator(`${selector} .slider`);
  const box = await slider.boundingBox();
  const y = box.y + box.height / 2;
  await page.mouse.move(box.x + box.width * from, y);
  await page.mouse.down();
  for (let i = 1; i <= 12; i++) {
    await page.mouse.move(box.x + box.width * (from + ((to - from) * i) / 12), y);
    await page.waitForTimeout(30);
  }
  await page.mouse.up();
}

// Types a value into a lil-gui number field and commits it.
export async function typeNumber(page, selector, value) {
  const input = page.locator(`${selector} input`);
  await input.fill(String(value));
  await input.press('Enter');
}

// WCAG 2.2 A and AA checked by axe-core in the page as it is now; `what` names the state in the
// failure. Each violation is listed with the rule, its help text and the elements it found.
const kAxeSource = join(root, 'tests/node_modules/axe-core/axe.min.js');
export async function accessibilityViolations(page) {
  if (!(await page.evaluate(() => typeof window.axe === 'object'))) await page.addScriptTag({ path: kAxeSource });
  return page.evaluate(async () => {
    const result = await window.axe.run(document, {
      runOnly: { type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa', 'wcag22a', 'wcag22aa'] },
      resultTypes: ['violations'],
    });
    return result.violations.map((v) => ({
      rule: v.id,
      help: v.help,
      nodes: v.nodes.slice(0, 6).map((n) => `${n.target.join(' ')}: ${n.failureSummary.split('\n').slice(1, 3).join(' ')}`),
      count: v.nodes.length,
    }));
  });
}
export async function assertAccessible(page, what) {
  const violations = await accessibilityViolations(page);
  const described = violations.map((v) => `${v.rule} (${v.count}): ${v.help}\n    ${v.nodes.join('\n    ')}`).join('\n');
  if (violations.length) throw new Error(`${what}: ${violations.length} WCAG 2.2 AA violations\n${described}`);
}

// An editor suite's server and browser (started before its tests, stopped after them), and for
// each test a fresh page on them in a browser context of its own (its own localStorage, so its
// own session). `finish` closes it and fails the test if the page logged errors, but for the
// `allowed` ones a test provokes on purpose.
export function editorSuite() {
  const suite = { server: null, browser: null };
  before(async () => {
    suite.server = await startServer();
    suite.browser = await launchBrowser();
  });
  after(async () => {
    await suite.browser?.close();
    await suite.server?.stop();
  });
  suite.fresh = async (options) => {
    const context = await suite.browser.newContext({ acceptDownloads: true, viewport: { width: 1280, height: 800 } });
    return { context, page: await openEditor(context, suite.server.base, options) };
  };
  suite.finish = async ({ context, page }, allowed = []) => {
    const problems = page.problems.filter((p) => !allowed.some((a) => a.test(p)));
    await context.close();
    assert.deepEqual(problems, [], 'the page logged errors');
  };
  // The session's parameters as the server has them.
  suite.parameters = async (page) => (await serverGet(suite.server.base, await sessionOf(page), '')).parameters;
  return suite;
}
export const near = (a, b, eps = 1e-6) => Math.abs(a - b) <= eps;
