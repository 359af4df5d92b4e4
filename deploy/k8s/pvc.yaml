# Shared models root: one directory per version; training Jobs write here, every replica reads.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: motion-models
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 5Gi
