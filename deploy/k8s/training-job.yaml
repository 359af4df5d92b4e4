# Trains a new model version into the shared models root by the shipped model's recipe (the image
# holds models/default.toml); activate it afterwards with
#   motionctl --server <replica> models activate v2   (on every replica)
apiVersion: batch/v1
kind: Job
metadata:
  name: motion-train-v2
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: motion-train
          image: motion-server:latest
          command: ["motion-train"]
          args: ["--config", "/etc/motion/models/default.toml", "--data", "/data/cmu", "--out", "/models/v2",
                 "--threads", "4"]
          env:
            - {name: OMP_NUM_THREADS, value: "4"}
          resources:
            requests: {cpu: "4", memory: 4Gi}
          volumeMounts:
            - {name: models, mountPath: /models}
            - {name: data, mountPath: /data, readOnly: true}
      volumes:
        - name: models
          persistentVolumeClaim: {claimName: motion-models}
        - name: data
          persistentVolumeClaim: {claimName: motion-mocap-data}
