// Core's layers use only the layers below them (docs/architecture.md): every #include of a
// header in core/include/mien/<layer>/ and core/src/<layer>/ is checked against this table.
//   node tests/tools/check_layers.mjs [REPOSITORY]
import { readdirSync, readFileSync, statSync } from 'node:fs';
import { join, relative, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = resolve(process.argv[2] || join(fileURLToPath(import.meta.url), '../../..'));
// A layer and the layers it may use.
const allowed = {
  base: [],
  model: ['base'],
  media: ['base'],
  speech: ['base', 'media'],
  animation: ['base', 'model', 'media', 'speech'],
  render: ['base', 'model', 'media'],
  io: ['base', 'model', 'media', 'speech', 'animation', 'render'],
};
const layers = Object.keys(allowed);

function* files(dir) {
  for (const name of readdirSync(dir)) {
    const path = join(dir, name);
    if (statSync(path).isDirectory()) yield* files(path);
    else if (/\.(cpp|hpp)$/.test(name)) yield path;
  }
}

const problems = [];
let checked = 0;
for (const top of ['core/include/mien', 'core/src']) {
  for (const layer of readdirSync(join(root, top))) {
    const dir = join(root, top, layer);
    if (!statSync(dir).isDirectory()) continue;
    if (!layers.includes(layer)) {
      problems.push(`${top}/${layer}: not a layer of docs/architecture.md`);
      continue;
    }
    for (const file of files(dir)) {
      checked += 1;
      const lines = readFileSync(file, 'utf8').split('\n');
      lines.forEach((line, i) => {
        const m = /^#include "(?:mien\/)?([a-z_]+)\/[^"]+"/.exec(line);
        if (!m || !layers.includes(m[1]) || m[1] === layer || allowed[layer].includes(m[1])) return;
        problems.push(`${relative(root, file)}:${i + 1}: the ${layer} layer includes ${m[1]}'s ${line.slice(10, -1)}`);
      });
    }
  }
}
if (problems.length) {
  console.error(problems.join('\n'));
  console.error(`check_layers: ${problems.length} include(s) against the layers (docs/architecture.md)`);
  process.exit(1);
}
console.log(`check_layers: ${checked} files of core keep to their layers`);
