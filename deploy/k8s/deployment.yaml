# The replicas: the image of docker/Dockerfile, each pod answering any request, since all state
# is in PostgreSQL (the /data volume holds only caches). The pod's name is its replica name.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mien
  labels:
    app.kubernetes.io/name: mien
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: mien
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mien
    spec:
      # SIGTERM closes event streams, lets requests in flight finish, and hands a running job
      # back to the queue for another replica.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
      containers:
        - name: mien
          image: mien:latest
          imagePullPolicy: IfNotPresent
          ports:
            - name: http
              containerPort: 8080
          envFrom:
            - configMapRef:
                name: mien-options
            - secretRef:
                name: mien-database
          env:
            - name: MIEN_REPLICA
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
          # Ready: up and reaching the database (health answers 503 without it), so a pod that
          # loses it leaves the Service. Live: the same, given a minute, so a database outage
          # does not restart every pod at once.
          readinessProbe:
            httpGet:
              path: /api/v1/health
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            httpGet:
              path: /api/v1/health
              port: http
            initialDelaySeconds: 10
            periodSeconds: 15
            timeoutSeconds: 3
            failureThreshold: 4
          # Rendering is what takes CPU: two render workers use about two cores under load.
          resources:
            requests:
              cpu: "1"
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          emptyDir: {}
