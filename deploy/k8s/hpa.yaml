# More replicas when rendering keeps them busy; never fewer than the three a replica's loss is
# tested with (tests/deploy/replicas.test.mjs).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: mien
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: mien
  minReplicas: 3
  maxReplicas: 12
  metrics:
    - type: Resource
      resource:
        name: cpu
        target:
          type: Utilization
          averageUtilization: 70
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300
