# Data-parallel training of N ranks as an Indexed Job: pod i is rank i (Kubernetes sets
# JOB_COMPLETION_INDEX, which `mmst train` reads as its rank when RANK is unset), WORLD_SIZE is
# the number of completions, MASTER_ADDR:MASTER_PORT is rank 0's pod through the headless Service.
# Every rank reads the same dataset and steps on its shard of each group batch (--batch agents per
# rank, so the group batch is --batch x WORLD_SIZE); rank 0 alone writes the checkpoint, its
# training state and log to /checkpoints. A rank that dies ends the others within --group-timeout
# with an error naming it; the Job fails (backoffLimit 0), and applying it again resumes the whole
# group from the last epoch's checkpoint (--resume; rank 0 shares the state with the others).
# Change completions, parallelism and WORLD_SIZE together.
apiVersion: batch/v1
kind: Job
metadata:
  name: mmst-train
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: training
spec:
  completionMode: Indexed
  completions: 2
  parallelism: 2
  backoffLimit: 0
  template:
    metadata:
      labels:
        app.kubernetes.io/name: mmst
        app.kubernetes.io/component: training
    spec:
      subdomain: mmst-train
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: trainer
          image: mmst:latest
          imagePullPolicy: IfNotPresent
          command: ["/usr/local/bin/mmst"]
          args:
            - train
            - --data
            - /data/train
            - --val
            - /data/val
            - --out
            - /checkpoints/mmst.mmst
            - --preset
            - cpu
            - --output-head
            - displacements
            - --elbo-weight
            - "1"
            - --optimizer
            - adam
            - --lr
            - "5e-4"
            - --epochs
            - "20"
            - --batch
            - "32"
            - --threads
            - "4"
            - --loader-threads
            - "2"
            - --group-timeout
            - "600"
            - --resume
          env:
            - name: WORLD_SIZE
              value: "2"
            - name: MASTER_ADDR
              value: mmst-train-0.mmst-train
            - name: MASTER_PORT
              value: "29500"
          ports:
            - name: rendezvous
              containerPort: 29500
              protocol: TCP
          resources:
            requests:
              cpu: "6"
              memory: 8Gi
            limits:
              cpu: "6"
              memory: 8Gi
          volumeMounts:
            - name: data
              mountPath: /data
              readOnly: true
            - name: checkpoints
              mountPath: /checkpoints
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: mmst-training-data
            readOnly: true
        - name: checkpoints
          persistentVolumeClaim:
            claimName: mmst-checkpoints
