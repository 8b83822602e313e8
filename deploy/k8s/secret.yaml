# The database every replica shares. Replace the URL (or create the Secret from your own
# tooling and drop this file): postgresql://USER:PASSWORD@HOST:5432/DATABASE.
apiVersion: v1
kind: Secret
metadata:
  name: mien-database
type: Opaque
stringData:
  MIEN_DATABASE: "postgresql://mien:change-me@postgres:5432/mien"
