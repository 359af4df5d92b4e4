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
---
# The motion capture the training Jobs read (training-job.yaml, --data /data/cmu): a copy of
# ../shared/data (152 MB).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: motion-mocap-data
spec:
  accessModes: ["ReadOnlyMany"]
  resources:
    requests:
      storage: 1Gi
