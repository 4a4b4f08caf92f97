# The shared volume of a luch render farm on Kubernetes: the scene goes in, the shards' parts
# and the merged image come out. ReadWriteMany because the shard pods run on many nodes at once
# (an NFS, CephFS, EFS, Filestore, Azure Files ... storage class; set storageClassName to yours).
# See docs/distributed.md.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: luch-farm
  labels:
    app.kubernetes.io/name: luch
spec:
  accessModes:
    - ReadWriteMany
  resources:
    requests:
      storage: 20Gi
