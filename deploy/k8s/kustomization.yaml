# Mien on Kubernetes: replicas on one PostgreSQL database (docs/operations.md, "Kubernetes").
#   kubectl apply -k deploy/k8s      (after putting the database's URL in secret.yaml)
# PostgreSQL itself is not here: use the cluster's own (an operator, or a managed database).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: mien
resources:
  - configmap.yaml
  - secret.yaml
  - deployment.yaml
  - service.yaml
  - hpa.yaml
