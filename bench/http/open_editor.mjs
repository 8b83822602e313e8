// How long the editor takes to open in a fresh browser context (no cache): from navigation to
// `body[data-ready=true]`, and its slowest resources. Headless Chromium (SwiftShader WebGL)
// against `mien serve --web web` on loopback.
//   node bench/http/open_editor.mjs [OPENS]   (tests/node_modules has playwright-core)
import { createRequire } from 'node:module';
import { percentile, startServer } from './lib.mjs';

const require = createRequire(new URL('../../tests/package.json', import.meta.url));
const { chromium } = require('playwright-core');
const opens = Number(process.argv[2] || 8);
const server = await startServer(process.env.MIEN_BIN || 'build/bin/mien', ['--web', 'web']);
const browser = await chromium.launch({
  executablePath: process.env.MIEN_CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
try {
  const times = [];
  let slowest = [];
  for (let i = 0; i < opens; i++) {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const page = await context.newPage();
    const t0 = Date.now();
    await page.goto(`${server.base}/`);
    await page.waitForSelector('body[data-ready=true]', { timeout: 60000 });
    times.push(Date.now() - t0);
    slowest = await page.evaluate(() =>
      performance
        .getEntriesByType('resource')
        .map((e) => [e.name.replace(location.origin, ''), Math.round(e.duration)])
        .sort((a, b) => b[1] - a[1])
        .slice(0, 4),
    );
    await context.close();
  }
  console.log(`editor ready after ${percentile(times, 50)} ms (median of ${opens}; min ${Math.min(...times)}, max ${Math.max(...times)})`);
  console.log(`slowest resources of the last open: ${slowest.map(([n, ms]) => `${n} ${ms} ms`).join(', ')}`);
} finally {
  await browser.close();
  await server.stop();
}
