# kubectl apply -k docker/k8s   (the three services; the Secret graspd-robot-token first).
# Point the images at your registry with `kustomize edit set image graspd-detection=REG/...:TAG`
# or an `images:` list here. Not a Kubernetes object: scripts/static-checks.sh validates the
# files it lists, and clutter-job.yaml, with kubernetes-validate.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - detection.yaml
  - planner.yaml
  - robot.yaml
