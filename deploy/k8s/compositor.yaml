# The compositors: a StatefulSet (pods compositor-0, compositor-1) behind a headless Service, so that
# "compositor" resolves to every ready pod's address: dns://compositor:7200 in the launcher's cluster
# file is one compositor per pod. The renderers connect to each compositor at the address the launcher
# resolved. deploy/README.md, "Kubernetes".
# Plain YAML subset, as deploy/docker-compose.yml: tests/deploy/validate_k8s.py reads it without PyYAML.
apiVersion: v1
kind: Service
metadata:
  name: compositor
  labels:
    app.kubernetes.io/name: ertvr-compositor
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: ertvr-compositor
  ports:
    - name: zmq
      port: 7200
      targetPort: 7200
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: compositor
spec:
  serviceName: compositor
  replicas: 2
  # All pods at once: compositors do not depend on each other.
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: ertvr-compositor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: ertvr-compositor
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
      containers:
        - name: compositor
          image: ertvr-service
          command: ["ertvr-composite"]
          env:
            - name: ERTVR_BIND
              value: "tcp://0.0.0.0:7200"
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
              containerPort: 7200
          # Only ready pods are in the Service's DNS answer: the counterpart of compose's health check.
          readinessProbe:
            tcpSocket:
              port: 7200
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
