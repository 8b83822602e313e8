// docker/compose.yaml, checked without a Docker engine: it parses, and everything it names
// exists and agrees with the Dockerfile and the nginx configuration the nginx test uses.
//   node tests/deploy/compose_check.mjs
import assert from 'node:assert/strict';
import { existsSync, readFileSync, statSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import yaml from 'js-yaml';

const docker = resolve(dirname(fileURLToPath(import.meta.url)), '../../docker');
const compose = yaml.load(readFileSync(join(docker, 'compose.yaml'), 'utf8'));
const dockerfile = readFileSync(join(docker, 'Dockerfile'), 'utf8');

const mien = compose.services.mien;
assert.ok(existsSync(resolve(docker, mien.build.context, mien.build.dockerfile)), 'the Dockerfile it builds');
assert.ok(mien.volumes.includes('mien-data:/data'), 'the named volume on /data');
assert.ok('mien-data' in compose.volumes, 'the volume is declared');
assert.match(dockerfile, /^VOLUME \/data$/m);
assert.match(dockerfile, /^EXPOSE 8080$/m);
assert.match(dockerfile, /^USER mien$/m);
assert.match(dockerfile, /HEALTHCHECK[\s\S]*\/api\/v1\/health/);
assert.ok(mien.ports.some((p) => p.endsWith(':8080')), 'port 8080');
assert.ok(mien.healthcheck.test.join(' ').includes('/api/v1/health'), 'the health check');
for (const name of Object.keys(mien.environment)) assert.match(name, /^MIEN_[A-Z_]+$/, name);

// The Dockerfile, as far as it can be checked without building it: both stages on Debian 12,
// every COPY source present (or a stage's output), every script it runs present and executable.
const repo = resolve(docker, '..');
const froms = [...dockerfile.matchAll(/^FROM (\S+)/gm)].map((m) => m[1]);
assert.equal(froms.length, 2, 'two stages');
for (const image of froms) assert.match(image, /^debian:bookworm(-slim)?$/);
for (const m of dockerfile.matchAll(/^COPY (?!--from)(\S+) (\S+)$/gm)) {
  if (m[1] !== '.') assert.ok(existsSync(join(repo, m[1])), `COPY ${m[1]}`);
}
for (const script of ['docker/build-stage', 'docker/runtime-stage', 'script/bootstrap']) {
  assert.ok(statSync(join(repo, script)).mode & 0o111, `${script} is executable`);
}
assert.match(dockerfile, /RUN docker\/build-stage --prefix \/opt\/mien/);
assert.match(dockerfile, /mien-runtime-stage \/opt\/mien/);
assert.match(readFileSync(join(docker, 'build-stage'), 'utf8'), /script\/bootstrap --build/);

const nginx = compose.services.nginx;
assert.deepEqual(nginx.profiles, ['proxy']);
assert.equal(nginx.depends_on.mien.condition, 'service_healthy');
for (const volume of nginx.volumes) {
  const [source] = volume.split(':');
  assert.ok(existsSync(resolve(docker, source)), `${source} exists`);
}
assert.match(readFileSync(join(docker, 'nginx/upstream.conf'), 'utf8'), /server mien:8080;/);

// The scale profile: PostgreSQL, three replicas on it, nginx in front of the three.
const replicas = Object.keys(compose.services).filter((name) => /^mien-\d+$/.test(name));
assert.equal(replicas.length, 3, 'three replicas');
const postgres = compose.services.postgres;
assert.deepEqual(postgres.profiles, ['scale']);
assert.match(postgres.image, /^postgres:15/);
assert.ok(postgres.healthcheck.test.includes('pg_isready'));
assert.ok(postgres.volumes.some((v) => v.startsWith('mien-postgres:')) && 'mien-postgres' in compose.volumes);
const upstreamScale = readFileSync(join(docker, 'nginx/upstream-scale.conf'), 'utf8');
const names = new Set();
for (const name of replicas) {
  const r = compose.services[name];
  assert.deepEqual(r.profiles, ['scale'], name);
  assert.equal(r.image, mien.image, `${name}: the image the mien service builds`);
  assert.equal(r.depends_on.postgres.condition, 'service_healthy');
  const url = new URL(r.environment.MIEN_DATABASE);
  assert.equal(url.protocol, 'postgresql:');
  assert.equal(url.hostname, 'postgres', `${name} reaches the postgres service`);
  assert.equal(url.pathname, `/${postgres.environment.POSTGRES_DB}`);
  assert.equal(url.username, postgres.environment.POSTGRES_USER);
  assert.ok(r.healthcheck.test.join(' ').includes('/api/v1/health'));
  assert.match(upstreamScale, new RegExp(`server ${name}:8080`), `upstream-scale.conf names ${name}`);
  names.add(r.environment.MIEN_REPLICA);
}
assert.equal(names.size, 3, 'each replica has its own name');
const front = compose.services['nginx-scale'];
assert.deepEqual(front.profiles, ['scale']);
for (const name of replicas) assert.equal(front.depends_on[name].condition, 'service_healthy');
assert.ok(front.volumes.some((v) => v.startsWith('./nginx/upstream-scale.conf:')));
for (const volume of front.volumes) assert.ok(existsSync(resolve(docker, volume.split(':')[0])), volume);
console.log('compose.yaml: ok');
