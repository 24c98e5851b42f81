# The launcher: a Job that renders one frame on the renderers and compositors of renderer.yaml and
# compositor.yaml, found through their headless Services by the image's own cluster file
# (/opt/ertvr/compose-cluster.json: dns://renderer:7100, dns://compositor:7200, names that resolve in
# this namespace), writes it to the ertvr-out volume and shuts the services down (their pods restart).
# Start it when every service pod is ready: the launcher resolves the names once (deploy/README.md).
# Plain YAML subset, as deploy/docker-compose.yml: tests/deploy/validate_k8s.py reads it without PyYAML.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ertvr-out
spec:
  accessModes: [ReadWriteOnce]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: launcher
spec:
  # A failed render is not retried blindly: its log says what it waited for.
  backoffLimit: 0
  # Bounds the whole Job (the launcher's own --timeout bounds each wait within it).
  activeDeadlineSeconds: 600
  ttlSecondsAfterFinished: 3600
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ertvr-launcher
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        fsGroup: 1000
      containers:
        - name: launcher
          image: ertvr
          command:
            - ertvr
            - render
            - /opt/ertvr/scenes/hydrogen.json
            - --cluster
            - /opt/ertvr/compose-cluster.json
            - --ship-blocks
            - --out
            - /out/frame.png
            - --timeout
            - "120"
            - --curve-key
            - /run/secrets/ertvr/launcher.key
            - --curve-server
            - /run/secrets/ertvr/service.pub
          volumeMounts:
            - name: out
              mountPath: /out
            - name: keys
              mountPath: /run/secrets/ertvr
              readOnly: true
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: ertvr-out
        - name: keys
          secret:
            secretName: ertvr-launcher-keys
            defaultMode: 256  # 0400: the key files readable by uid 1000 only
