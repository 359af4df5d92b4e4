# Headless service: gRPC clients resolve every replica and balance per stream with
# round_robin (grpc "dns:///motion-server:50051"), or put Envoy in front. A plain ClusterIP
# would pin each client's HTTP/2 connection, and thus all its streams, to one replica.
apiVersion: v1
kind: Service
metadata:
  name: motion-server
  labels: {app: motion-server}
spec:
  clusterIP: None
  selector: {app: motion-server}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9464, targetPort: metrics}
