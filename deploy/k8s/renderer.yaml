# The renderers: a StatefulSet (pods renderer-0, renderer-1, ...) behind a headless Service, so that the
# name "renderer" resolves to every ready pod's own address (one A record each), which the launcher's
# dns://renderer:7100 (the image's /opt/ertvr/compose-cluster.json) expands to one renderer per pod.
# Every pod is also addressable on its own as renderer-N.renderer. deploy/README.md, "Kubernetes".
# Plain YAML subset, as deploy/docker-compose.yml: tests/deploy/validate_k8s.py reads it without PyYAML.
apiVersion: v1
kind: Service
metadata:
  name: renderer
  labels:
    app.kubernetes.io/name: ertvr-renderer
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: ertvr-renderer
  ports:
    - name: zmq
      port: 7100
      targetPort: 7100
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: renderer
spec:
  serviceName: renderer
  replicas: 3
  # All pods at once: renderers do not depend on each other.
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: ertvr-renderer
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ertvr-renderer
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
      containers:
        - name: renderer
          image: ertvr-service
          command: ["ertvr-render"]
          env:
            - name: ERTVR_BIND
              value: "tcp://0.0.0.0:7100"
            - name: ERTVR_LOG_LEVEL
              value: "info"
            # A standing service: it waits this long for a launcher, then exits and is restarted.
            - name: ERTVR_IDLE_TIMEOUT
              value: "3600"
            - name: ERTVR_REPLY_TIMEOUT
              value: "60"
            - name: ERTVR_LAUNCHER_TIMEOUT
              value: "10"
            - name: ERTVR_CURVE_KEY
              value: /run/secrets/ertvr/service.key
            - name: ERTVR_CURVE_ALLOWED
              value: /run/secrets/ertvr/allowed-clients.txt
          ports:
            - name: zmq
              containerPort: 7100
          # Only ready pods are in the Service's DNS answer: the counterpart of compose's health check.
          readinessProbe:
            tcpSocket:
              port: 7100
            periodSeconds: 2
            failureThreshold: 3
          volumeMounts:
            - name: keys
              mountPath: /run/secrets/ertvr
              readOnly: true
      volumes:
        - name: keys
          secret:
            secretName: ertvr-service-keys
            defaultMode: 256  # 0400: the key files readable by uid 1000 only
