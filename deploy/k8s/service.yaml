# One address for every replica. Event streams are long requests: any replica serves them, and
# a client whose replica goes away reconnects and catches up (docs/operations.md).
apiVersion: v1
kind: Service
metadata:
  name: mien
  labels:
    app.kubernetes.io/name: mien
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: mien
  ports:
    - name: http
      port: 80
      targetPort: http
