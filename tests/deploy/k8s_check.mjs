// deploy/k8s, checked without a cluster: every manifest parses and is the kind it should be;
// names and labels join up (Deployment, Service, HPA, ConfigMap, Secret); the probes, port and
// user agree with the Dockerfile; every option is one `mien serve` has; and the replicas run as
// the compose "scale" profile's do (the same options, image and health check).
//   node tests/deploy/k8s_check.mjs       (MIEN_BIN: the mien executable, for its options)
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { readFileSync, readdirSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import yaml from 'js-yaml';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const k8s = join(root, 'deploy/k8s');
const load = (file) => yaml.load(readFileSync(join(k8s, file), 'utf8'));

const kustomization = load('kustomization.yaml');
assert.equal(kustomization.kind, 'Kustomization');
const files = readdirSync(k8s).filter((f) => f.endsWith('.yaml') && f !== 'kustomization.yaml');
assert.deepEqual([...kustomization.resources].sort(), files.sort(), 'kustomization lists every manifest');
const byKind = {};
for (const file of files) {
  const m = load(file);
  assert.ok(m.apiVersion && m.kind && m.metadata?.name, `${file}: apiVersion, kind, metadata.name`);
  byKind[m.kind] = m;
}
for (const kind of ['Deployment', 'Service', 'HorizontalPodAutoscaler', 'ConfigMap', 'Secret'])
  assert.ok(byKind[kind], `a ${kind}`);
const { Deployment: deployment, Service: service, HorizontalPodAutoscaler: hpa, ConfigMap: config, Secret: secret } =
  byKind;

// The Deployment: its selector picks its pods, the Service's picks them too.
assert.equal(deployment.apiVersion, 'apps/v1');
const labels = deployment.spec.template.metadata.labels;
for (const [k, v] of Object.entries(deployment.spec.selector.matchLabels)) assert.equal(labels[k], v, `pod label ${k}`);
for (const [k, v] of Object.entries(service.spec.selector)) assert.equal(labels[k], v, `Service selector ${k}`);
assert.ok(deployment.spec.replicas >= 3, 'at least three replicas');
const [container] = deployment.spec.template.spec.containers;

// Port, probes and user as the image has them.
const dockerfile = readFileSync(join(root, 'docker/Dockerfile'), 'utf8');
const exposed = Number(/^EXPOSE (\d+)$/m.exec(dockerfile)[1]);
const port = container.ports.find((p) => p.name === 'http');
assert.equal(port.containerPort, exposed, 'the container port is the one the image exposes');
assert.equal(service.spec.ports[0].targetPort, 'http');
for (const probe of ['readinessProbe', 'livenessProbe']) {
  assert.equal(container[probe].httpGet.path, '/api/v1/health', `${probe} path`);
  assert.equal(container[probe].httpGet.port, 'http', `${probe} port`);
}
assert.ok(container.livenessProbe.failureThreshold * container.livenessProbe.periodSeconds >= 60,
  'liveness gives a database outage a minute before restarting pods');
const uid = Number(/useradd --system --uid (\d+)/.exec(readFileSync(join(root, 'docker/runtime-stage'), 'utf8'))[1]);
assert.equal(deployment.spec.template.spec.securityContext.runAsUser, uid, 'runAsUser is the image user mien');
assert.equal(container.volumeMounts.find((v) => v.name === 'data').mountPath, /^ENV[\s\S]*MIEN_DATA=(\S+)/m.exec(dockerfile)[1]);
assert.ok(container.resources.requests.cpu, 'a CPU request (the autoscaler works from it)');

// ConfigMap and Secret reach the pods; the database URL is the Secret's alone.
const from = container.envFrom.map((e) => e.configMapRef?.name ?? e.secretRef?.name);
assert.ok(from.includes(config.metadata.name) && from.includes(secret.metadata.name), 'envFrom the ConfigMap and Secret');
assert.deepEqual(Object.keys(secret.stringData), ['MIEN_DATABASE']);
assert.match(secret.stringData.MIEN_DATABASE, /^postgresql:\/\//);
assert.ok(!('MIEN_DATABASE' in config.data), 'the URL (with its password) is not in the ConfigMap');
assert.equal(container.env.find((e) => e.name === 'MIEN_REPLICA').valueFrom.fieldRef.fieldPath, 'metadata.name');

// The autoscaler scales this Deployment on CPU, from no fewer replicas than it starts with.
assert.equal(hpa.apiVersion, 'autoscaling/v2');
assert.equal(hpa.spec.scaleTargetRef.kind, 'Deployment');
assert.equal(hpa.spec.scaleTargetRef.name, deployment.metadata.name);
assert.ok(hpa.spec.minReplicas >= 3 && hpa.spec.maxReplicas > hpa.spec.minReplicas);
assert.equal(hpa.spec.metrics[0].resource.name, 'cpu');

// Every option is one `mien serve` takes.
const mien = process.env.MIEN_BIN || join(root, 'build/bin/mien');
const help = execFileSync(mien, ['serve', '--help'], { encoding: 'utf8' });
const options = new Set([...help.matchAll(/\(Env:(MIEN_[A-Z_]+)\)/g)].map((m) => m[1]));
const named = [...Object.keys(config.data), ...Object.keys(secret.stringData), ...container.env.map((e) => e.name)];
for (const name of named) assert.ok(options.has(name), `${name} is an option of mien serve`);

// As the compose scale profile runs its replicas: the same options (values may differ only in
// what is the deployment's: the database's host and the replica's name), image and health check.
const compose = yaml.load(readFileSync(join(root, 'docker/compose.yaml'), 'utf8'));
const replica = compose.services['mien-1'];
assert.deepEqual(replica.profiles, ['scale']);
for (const name of Object.keys(replica.environment)) assert.ok(options.has(name), `compose: ${name} is an option`);
const composeOptions = Object.keys(replica.environment).filter((n) => !['MIEN_API_KEY', 'MIEN_REPLICA'].includes(n));
assert.deepEqual(composeOptions.sort(), [...Object.keys(config.data), 'MIEN_DATABASE'].sort(), 'the same options');
for (const [name, value] of Object.entries(config.data)) assert.equal(replica.environment[name], value, name);
assert.equal(container.image, replica.image, 'the same image');
assert.ok(replica.healthcheck.test.join(' ').includes(container.readinessProbe.httpGet.path), 'the same health check');
console.log('deploy/k8s: ok');
