// Three `mien serve` replicas on one real PostgreSQL (a scratch server, initdb as an unprivileged
// user) behind Debian's nginx with the compose "scale" profile's configuration (only the
// addresses and the listen port are this test's). Eight clients edit through nginx at random;
// the replica that holds the editor's event stream, and runs an export, is killed with -9 in the
// middle. Then: no acknowledged edit is lost, no two edits won from one revision, the editor's
// own event client (web/src/api.js) reconnects to a live replica and catches up, and the export
// is finished by another replica once its lease runs out. A live stream (docs/live.md) on the
// killed replica reconnects through nginx to another and goes on with the same session.
//   node --test tests/deploy/replicas.test.mjs      (MIEN_BIN: the mien executable)
import assert from 'node:assert/strict';
import { execFileSync, spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync, writeFileSync, mkdirSync } from 'node:fs';
import { createRequire } from 'node:module';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';

import { Api, openEvents } from '../../web/src/api.js';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const mien = process.env.MIEN_BIN || join(root, 'build/bin/mien');
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const WebSocket = globalThis.WebSocket ?? createRequire(join(root, 'tests/package.json'))('ws');

// A live stream through nginx: resolves at `ready` (or with null when the handshake fails), and
// collects every text message; `next(type)` waits for one of a type not yet taken.
function openLive(wsBase, session) {
  return new Promise((resolveLive) => {
    const ws = new WebSocket(`${wsBase}/sessions/${session.id}/live`, ['mien.live.v1', `bearer.${session.token}`]);
    const live = { ws, messages: [], taken: 0, closed: null };
    live.next = async (type, ms = 20000) => {
      const end = Date.now() + ms;
      for (;;) {
        const at = live.messages.findIndex((m, i) => i >= live.taken && m.type === type);
        if (at >= 0) {
          live.taken = at + 1;
          return live.messages[at];
        }
        if (live.closed || Date.now() > end) return null;
        await sleep(20);
      }
    };
    ws.onmessage = (e) => {
      if (typeof e.data !== 'string') return;
      const m = JSON.parse(e.data);
      live.messages.push(m);
      if (m.type === 'ready') resolveLive(live);
    };
    ws.onerror = () => resolveLive(null);
    ws.onclose = (e) => {
      live.closed = e.code;
      resolveLive(null);
    };
  });
}

function freePort() {
  return new Promise((resolvePort) => {
    const s = createServer().listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolvePort(port));
    });
  });
}

function startReplica(name, url, data) {
  const child = spawn(
    mien,
    ['serve', '--port', '0', '--database', url, '--data', data, '--replica', name, '--job-lease', '2', '--threads', '24'],
    { stdio: ['ignore', 'ignore', 'pipe'] },
  );
  return new Promise((resolveReplica, reject) => {
    let log = '';
    const timer = setTimeout(() => reject(new Error(`${name} did not start:\n${log}`)), 20000);
    child.stderr.on('data', (chunk) => {
      log += chunk;
      const m = /listening on http:\/\/127\.0\.0\.1:(\d+)/.exec(log);
      if (m) {
        clearTimeout(timer);
        resolveReplica({ name, child, port: Number(m[1]), base: `http://127.0.0.1:${m[1]}` });
      }
    });
    child.on('exit', (code) => reject(new Error(`${name} exited with ${code}:\n${log}`)));
  });
}

async function json(response) {
  const text = await response.text();
  try {
    return JSON.parse(text);
  } catch {
    return { text };
  }
}

test('three replicas on PostgreSQL behind nginx lose nothing when one is killed', { timeout: 180000 }, async () => {
  const scratch = mkdtempSync(join(tmpdir(), 'mien-replicas-'));
  const pgDir = mkdtempSync('/tmp/mien-replicas-pg.');
  const processes = [];
  try {
    const url = execFileSync(join(root, 'script/lib/scratch-postgres'), ['start', pgDir], { encoding: 'utf8' }).trim();
    const replicas = [];
    for (const name of ['r1', 'r2', 'r3']) replicas.push(await startReplica(name, url, join(scratch, name)));
    processes.push(...replicas.map((r) => r.child));

    // nginx with the scale profile's upstream and the proxy profile's server block.
    const proxyPort = await freePort();
    let upstream = readFileSync(join(root, 'docker/nginx/upstream-scale.conf'), 'utf8');
    replicas.forEach((r, i) => {
      upstream = upstream.replace(`server mien-${i + 1}:8080`, `server 127.0.0.1:${r.port}`);
    });
    assert.doesNotMatch(upstream, /mien-\d:8080/, 'upstream-scale.conf changed shape');
    const site = readFileSync(join(root, 'docker/nginx/mien.conf'), 'utf8').replace('listen 80;', `listen 127.0.0.1:${proxyPort};`);
    assert.match(site, new RegExp(`listen 127.0.0.1:${proxyPort};`), 'mien.conf changed shape');
    mkdirSync(join(scratch, 'nginx-tmp'));
    writeFileSync(join(scratch, 'upstream.conf'), upstream);
    writeFileSync(join(scratch, 'mien.conf'), site);
    writeFileSync(
      join(scratch, 'nginx.conf'),
      `daemon off;\nworker_processes 1;\npid ${scratch}/nginx.pid;\nerror_log ${scratch}/error.log warn;\nevents {}\n` +
        `http {\n  access_log ${scratch}/access.log;\n  client_body_temp_path ${scratch}/nginx-tmp/body;\n` +
        `  proxy_temp_path ${scratch}/nginx-tmp/proxy;\n  fastcgi_temp_path ${scratch}/nginx-tmp/fastcgi;\n` +
        `  uwsgi_temp_path ${scratch}/nginx-tmp/uwsgi;\n  scgi_temp_path ${scratch}/nginx-tmp/scgi;\n` +
        `  include ${scratch}/upstream.conf;\n  include ${scratch}/mien.conf;\n}\n`,
    );
    const nginx = spawn('nginx', ['-c', join(scratch, 'nginx.conf'), '-e', join(scratch, 'error.log')], {
      stdio: 'ignore',
    });
    processes.push(nginx);
    const base = `http://127.0.0.1:${proxyPort}/api/v1`;
    for (let i = 0; i < 100; i++) {
      try {
        if ((await fetch(`${base}/health`)).ok) break;
      } catch {
        // not up yet
      }
      await sleep(100);
    }

    // Sessions: one each for the clients' key frames, and two they all edit with If-Match.
    const create = async (body = {}) => json(await fetch(`${base}/sessions`, { method: 'POST', body: JSON.stringify(body) }));
    const shared = [await create(), await create()];
    const auth = (s) => ({ Authorization: `Bearer ${s.token}` });

    // The editor's event stream, through nginx, with the editor's own client.
    const editor = new Api(base);
    editor.session = { id: shared[0].id, token: shared[0].token };
    const seen = []; // {type, revision, replica, at}
    const stream = openEvents(editor, (event) => {
      const data = JSON.parse(event.data || '{}');
      seen.push({ type: event.type, revision: data.revision, replica: data.replica, at: performance.now() });
    });
    for (let i = 0; i < 100 && !seen.some((e) => e.type === 'hello'); i++) await sleep(50);
    const victimName = seen.find((e) => e.type === 'hello')?.replica;
    const victim = replicas.find((r) => r.name === victimName);
    assert.ok(victim, `the stream's hello names its replica (${victimName})`);

    // A live stream on the replica that will be killed (nginx picks the replica: streams are
    // opened until one lands there), recording what it says into its session.
    const wsBase = base.replace('http', 'ws');
    const talker = await create();
    let live = null;
    for (let attempt = 0; attempt < 12 && !live; attempt++) {
      const candidate = await openLive(wsBase, talker);
      if (candidate && candidate.messages[0].replica === victimName) live = candidate;
      else candidate?.ws.close();
    }
    assert.ok(live, `a live stream lands on ${victimName}`);
    live.ws.send(JSON.stringify({ type: 'configure', record: true }));
    live.ws.send(JSON.stringify({ type: 'text', text: 'First words before the kill.', flush: true }));
    assert.ok(await live.next('recorded'), 'the live stream recorded its first words');

    // An export started on the replica that will be killed, running when it is.
    const exporter = await create();
    for (const [frame, jaw] of [[0, 0], [299, 20]])
      await fetch(`${victim.base}/api/v1/sessions/${exporter.id}/keyframes`, {
        method: 'POST',
        headers: auth(exporter),
        body: JSON.stringify({ frame, parameters: { jawangle: jaw } }),
      });
    // (Any replica may take a job; the one it was submitted to is woken at once, so it nearly
    // always does. Until one runs there, another is started.)
    const psql = (sql) => execFileSync('psql', [url, '-qAt', '-c', sql], { encoding: 'utf8' }).trim();
    let job;
    for (let attempt = 0; attempt < 5 && !job; attempt++) {
      const started = await json(
        await fetch(`${victim.base}/api/v1/sessions/${exporter.id}/exports`, {
          method: 'POST',
          headers: auth(exporter),
          body: JSON.stringify({ format: 'gif', width: 160, height: 160 }),
        }),
      );
      assert.equal(started.frames_total, 300);
      let owner = '';
      for (let i = 0; i < 200 && !owner; i++) {
        owner = psql(`SELECT owner FROM jobs WHERE id = '${started.id}' AND state = 'running'`);
        if (!owner) await sleep(25);
      }
      if (owner === victimName) job = started;
    }
    assert.ok(job, `an export runs on ${victimName}`);
    for (let i = 0; i < 200; i++) {
      const s = await json(await fetch(`${victim.base}/api/v1/jobs/${job.id}`, { headers: auth(exporter) }));
      if (s.state === 'running' && s.frames_done > 0) break;
      await sleep(25);
    }

    live.ws.send(JSON.stringify({ type: 'text', text: 'These words go on and on, and are cut off by the kill of the replica that speaks them.', flush: true }));

    // Eight clients: key frames on their own session, If-Match edits on the shared ones.
    const acknowledged = []; // {session, frame} of key frames that got 201
    const wins = []; // {session, from, to, smile} of PATCHes that got 200
    let unknown = 0; // requests whose answer was lost (502, reset): they may or may not have landed
    let refused = 0; // 412: another client won that revision
    let stop = false;
    const client = async (index) => {
      const own = await create();
      let frame = 0;
      while (!stop) {
        try {
          if (Math.random() < 0.5) {
            const f = frame++;
            const r = await fetch(`${base}/sessions/${own.id}/keyframes`, {
              method: 'POST',
              headers: auth(own),
              body: JSON.stringify({ frame: f, parameters: { jawangle: Math.round(Math.random() * 20) } }),
            });
            await r.arrayBuffer();
            if (r.status === 201) acknowledged.push({ session: own, frame: f });
            else unknown++;
          } else {
            const s = shared[index % 2];
            const current = await fetch(`${base}/sessions/${s.id}`, { headers: auth(s) });
            await current.arrayBuffer();
            if (current.status !== 200) {
              unknown++;
              continue;
            }
            const etag = current.headers.get('etag');
            const smile = Math.round(Math.random() * 1000) / 1000;
            const r = await fetch(`${base}/sessions/${s.id}/parameters`, {
              method: 'PATCH',
              headers: { ...auth(s), 'If-Match': etag },
              body: JSON.stringify({ smile }),
            });
            const body = await json(r);
            if (r.status === 200) wins.push({ session: s.id, from: Number(etag.slice(2, -1)), to: body.revision, smile });
            else if (r.status === 412) refused++;
            else unknown++;
          }
        } catch {
          unknown++; // the connection itself failed
        }
      }
    };
    const clients = Array.from({ length: 8 }, (_, i) => client(i));
    await sleep(1500);
    const killedAt = acknowledged.length + wins.length;
    victim.child.kill('SIGKILL');
    await sleep(3500);
    stop = true;
    await Promise.all(clients);
    assert.ok(killedAt > 20 && acknowledged.length + wins.length > killedAt + 20, 'edits went on after the kill');

    // 0 acknowledged edits lost: every acknowledged key frame is there, on any live replica.
    const bySession = new Map();
    for (const a of acknowledged) bySession.set(a.session.id, a.session);
    for (const s of bySession.values()) {
      const animation = await json(await fetch(`${base}/sessions/${s.id}/animation`, { headers: auth(s) }));
      const frames = new Set(animation.keyframes.map((k) => k.frame));
      for (const a of acknowledged.filter((x) => x.session.id === s.id))
        assert.ok(frames.has(a.frame), `the acknowledged key frame ${a.frame} of ${s.id} is kept`);
    }
    // 0 lost updates: each acknowledged If-Match edit moved its session on by one revision, and
    // no revision was won twice.
    for (const s of shared) {
      const mine = wins.filter((w) => w.session === s.id);
      for (const w of mine) assert.equal(w.to, w.from + 1);
      assert.equal(new Set(mine.map((w) => w.from)).size, mine.length, 'two edits won from one revision');
      const now = await json(await fetch(`${base}/sessions/${s.id}`, { headers: auth(s) }));
      const last = mine.reduce((a, w) => (w.to > (a?.to ?? 0) ? w : a), null);
      assert.ok(now.revision >= last.to);
      if (now.revision === last.to) assert.equal(now.parameters.smile, last.smile, 'the last acknowledged value holds');
    }

    // The live stream was closed by the kill; its client reconnects through nginx, lands on a live
    // replica, and goes on with the same session, which kept what was recorded before.
    for (let i = 0; i < 100 && live.closed === null; i++) await sleep(50);
    assert.ok(live.closed !== null, 'the live stream ended with its replica');
    let again = null;
    for (let attempt = 0; attempt < 20 && !again; attempt++) {
      again = await openLive(wsBase, talker);
      if (!again) await sleep(250);
    }
    assert.ok(again, 'the live stream reconnected through nginx');
    assert.notEqual(again.messages[0].replica, victimName, 'to a live replica');
    again.ws.send(JSON.stringify({ type: 'configure', record: true }));
    again.ws.send(JSON.stringify({ type: 'text', text: 'Back again.', flush: true }));
    assert.ok(await again.next('recorded'), 'the reconnected stream recorded into the session');
    again.ws.close();
    const spoken = (await json(await fetch(`${base}/sessions/${talker.id}`, { headers: auth(talker) }))).animation.speech;
    const texts = spoken.map((c) => c.text);
    assert.ok(texts.includes('First words before the kill.'), `kept from before the kill: ${texts}`);
    assert.ok(texts.includes('Back again.'), `recorded after reconnecting: ${texts}`);
    assert.ok(spoken.at(-1).start > spoken[0].start, 'after what was said before');

    // The event stream reconnected to a live replica and caught up with the session's revision.
    const finalRevision = (await json(await fetch(`${base}/sessions/${shared[0].id}`, { headers: auth(shared[0]) })))
      .revision;
    for (let i = 0; i < 100 && !seen.some((e) => e.revision === finalRevision); i++) await sleep(50);
    const hellos = seen.filter((e) => e.type === 'hello');
    assert.ok(hellos.length >= 2, 'the stream reconnected');
    assert.notEqual(hellos.at(-1).replica, victimName, 'to a live replica');
    assert.ok(seen.some((e) => e.revision === finalRevision), `the stream caught up to revision ${finalRevision}`);

    // A change through one live replica reaches a stream on the other (LISTEN/NOTIFY).
    const [a, b] = replicas.filter((r) => r !== victim);
    const direct = new Api(`${a.base}/api/v1`);
    direct.session = editor.session;
    const fanned = [];
    const streamA = openEvents(direct, (event) => {
      if (event.type === 'change') fanned.push({ revision: JSON.parse(event.data).revision, at: performance.now() });
    });
    await sleep(500);
    const delays = [];
    for (let i = 0; i < 20; i++) {
      const sent = performance.now();
      const r = await fetch(`${b.base}/api/v1/sessions/${shared[0].id}/parameters`, {
        method: 'PATCH',
        headers: auth(shared[0]),
        body: JSON.stringify({ eyebrow: i / 40 }),
      });
      const { revision } = await json(r);
      for (let k = 0; k < 100 && !fanned.some((e) => e.revision === revision); k++) await sleep(5);
      const arrived = fanned.find((e) => e.revision === revision);
      assert.ok(arrived, `revision ${revision} made on ${b.name} reached the stream on ${a.name}`);
      delays.push(arrived.at - sent);
    }
    streamA.close();
    stream.close();
    delays.sort((x, y) => x - y);
    console.log(
      `replicas: ${acknowledged.length} key frames and ${wins.length} If-Match edits acknowledged, ${refused} refused ` +
        `(412), ${unknown} unanswered; ${victimName} killed after ${killedAt}. Event fan-out from PATCH sent to ` +
        `event received: median ${delays[10].toFixed(1)} ms, max ${delays.at(-1).toFixed(1)} ms.`,
    );

    // The export the killed replica was running is finished by another.
    let status;
    for (let i = 0; i < 600; i++) {
      status = await json(await fetch(`${base}/jobs/${job.id}`, { headers: auth(exporter) }));
      if (status.state === 'done' || status.state === 'failed') break;
      await sleep(100);
    }
    assert.equal(status.state, 'done', JSON.stringify(status));
    assert.equal(status.frames_done, 300);
    const gif = Buffer.from(await (await fetch(`${base}/jobs/${job.id}/result`, { headers: auth(exporter) })).arrayBuffer());
    assert.equal(gif.subarray(0, 6).toString(), 'GIF89a');
    const [ranOn, attempts] = psql(`SELECT owner || ' ' || attempts FROM jobs WHERE id = '${job.id}'`).split(' ');
    assert.notEqual(ranOn, victimName, 'another replica finished it');
    assert.equal(attempts, '2', 'it was started twice: on the killed replica, then again');
  } finally {
    // nginx is stopped (SIGTERM: its master stops its worker and exits), the replicas killed. A
    // SIGKILLed nginx master left its worker running after the test.
    const stopped = processes.map(
      (p) => new Promise((resolve) => (p.exitCode !== null || p.signalCode !== null ? resolve() : p.once('exit', resolve))),
    );
    for (const p of processes) p.kill(p.spawnargs[0] === 'nginx' ? 'SIGTERM' : 'SIGKILL');
    await Promise.race([Promise.all(stopped), sleep(5000)]);
    execFileSync(join(root, 'script/lib/scratch-postgres'), ['stop', pgDir]);
    rmSync(scratch, { recursive: true, force: true });
  }
});
