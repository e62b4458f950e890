apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - configmap.yaml
  - deployment.yaml
  - models-pvc.yaml
  - service.yaml
  - hpa.yaml
  - pdb.yaml
  - podmonitor.yaml
