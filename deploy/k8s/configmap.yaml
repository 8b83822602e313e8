# The options every replica runs with: each is a `mien serve` option by its environment name
# (mien serve --help). The database's URL is the Secret's.
apiVersion: v1
kind: ConfigMap
metadata:
  name: mien-options
data:
  MIEN_THREADS: "64"
  MIEN_RENDER_WORKERS: "2"
  MIEN_SESSION_TTL: "30"
  MIEN_JOB_LEASE: "30"
  MIEN_DATABASE_POOL: "8"
