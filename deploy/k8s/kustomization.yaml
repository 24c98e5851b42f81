# kubectl apply -k deploy/k8s: the services, the launcher Job and the CURVE key Secrets, in namespace
# ertvr. The Secrets are made from the key files of `ertvr keygen` in deploy/k8s/keys/ (never commit
# them; deploy/README.md, "Kubernetes"); the image names can be pointed at a registry here (images:).
# Plain YAML subset, as deploy/docker-compose.yml: tests/deploy/validate_k8s.py reads it without PyYAML.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: ertvr
resources:
  - renderer.yaml
  - compositor.yaml
  - launcher.yaml
secretGenerator:
  # What every renderer and compositor needs: the services' key pair and the clients they admit.
  - name: ertvr-service-keys
    files:
      - keys/service.key
      - keys/allowed-clients.txt
  # What the launcher needs: its own key pair and the services' public key.
  - name: ertvr-launcher-keys
    files:
      - keys/launcher.key
      - keys/service.pub
generatorOptions:
  # Fixed names, so a Job applied on its own (kubectl apply -f launcher.yaml) finds them too.
  disableNameSuffixHash: true
