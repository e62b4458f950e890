# The prediction service. Integer CPU requests equal to limits put the pod in the Guaranteed QoS
# class, so the kubelet's static CPU manager gives it exclusive CPUs; mmst-server then pins one
# worker to each CPU of its cpuset (--workers 0 = every allowed CPU), per model version.
# Models come from a model repository on a shared volume (models-pvc.yaml), watched every 30 s:
# a new version folder is loaded, warmed up and takes calls without a restart (deploy/README.md,
# "Shipping a model"). The first pod seeds an empty volume with the image's own repository.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: mmst-server
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
spec:
  replicas: 2
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: mmst
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mmst
        app.kubernetes.io/component: server
    spec:
      # Longer than the preStop pause (5 s) plus the server's drain (MMST_GRACE_PERIOD_S = 20 s).
      terminationGracePeriodSeconds: 35
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      volumes:
        - name: models
          persistentVolumeClaim:
            claimName: mmst-models
      initContainers:
        # An empty repository volume gets the image's (the shipped model and the faithful one).
        - name: seed-models
          image: mmst:latest
          imagePullPolicy: IfNotPresent
          command: ["/bin/sh", "-c", "[ -n \"$(ls -A /models)\" ] || cp -r /usr/local/share/mmst/models/. /models/"]
          volumeMounts:
            - name: models
              mountPath: /models
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
      containers:
        - name: mmst-server
          image: mmst:latest
          imagePullPolicy: IfNotPresent
          args: ["--port", "50051", "--metrics-port", "9090", "--workers", "0", "--model-repository", "/models",
                 "--repository-poll-s", "30"]
          envFrom:
            - configMapRef:
                name: mmst-server
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: metrics
              containerPort: 9090
              protocol: TCP
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              cpu: "2"
              memory: 2Gi
          # grpc.health.v1 turns SERVING only after the model is loaded and every worker warmed up
          # (about 5 s for the cpu preset; the startup probe allows 120 s).
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          lifecycle:
            preStop:
              # Leave the endpoints before SIGTERM starts the drain.
              exec:
                command: ["/bin/sleep", "5"]
          volumeMounts:
            - name: models
              mountPath: /models
              readOnly: true
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
