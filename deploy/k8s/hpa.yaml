# Scale on active sessions per replica (motion_sessions_active, exposed to the HPA through
# prometheus-adapter as a pods metric).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: motion-server
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: motion-server}
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Pods
      pods:
        metric: {name: motion_sessions_active}
        target: {type: AverageValue, averageValue: "200"}
  behavior:
    scaleDown:
      stabilizationWindowSeconds: 300   # streams are long-lived; do not flap
