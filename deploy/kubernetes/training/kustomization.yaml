# A data-parallel training job (kubectl apply -k deploy/kubernetes/training/), apart from the
# serving manifests one level up.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - volumes.yaml
  - service.yaml
  - job.yaml
