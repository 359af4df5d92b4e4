# motion-server replicas. One replica uses every core of its node through batching; scale out
# with more replicas (HPA on active sessions, see hpa.yaml). A stream stays on one replica;
# clients reconnect with their last pose as a pose seed to continue elsewhere.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: motion-server
  labels: {app: motion-server}
spec:
  replicas: 2
  selector:
    matchLabels: {app: motion-server}
  template:
    metadata:
      labels: {app: motion-server}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9464"
    spec:
      terminationGracePeriodSeconds: 20   # > shutdown_deadline_seconds
      containers:
        - name: motion-server
          image: motion-server:latest
          args: ["--listen", "0.0.0.0:50051", "--metrics", "0.0.0.0:9464",
                 "--inference-threads", "2", "--shutdown-deadline", "10"]
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9464}
          env:
            - {name: OMP_NUM_THREADS, value: "2"}
          readinessProbe:   # NOT_SERVING until the model is loaded and warm, and first on shutdown
            grpc: {port: 50051}
            periodSeconds: 2
          livenessProbe:
            tcpSocket: {port: 50051}
            initialDelaySeconds: 10
            periodSeconds: 10
          resources:
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: models, mountPath: /models}
      volumes:
        - name: models
          persistentVolumeClaim: {claimName: motion-models}
