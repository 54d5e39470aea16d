# A swarmlight wind envelope as a Kubernetes Indexed Job: pod k gets JOB_COMPLETION_INDEX = k
# and walks wind direction k (CHUNK = 1) of the grid into the shared volume, keeping each cell
# it ends under /data/envelope/cells (a retried pod reads them back and flies only the rest).
# completions = ceil(8 directions / CHUNK). Every pod must run the same flags (the cells carry
# their fingerprint). Collect afterwards from any pod or machine that mounts the volume:
#   swarmlight envelope --collect /data/envelope
#
# The image is the release binary and the assets, e.g.
#   FROM debian:bookworm-slim
#   COPY target/release/swarmlight /usr/local/bin/
#   COPY assets /opt/swarmlight/assets
apiVersion: batch/v1
kind: Job
metadata:
  name: swarmlight-envelope
spec:
  completionMode: Indexed
  completions: 8           # directions / CHUNK
  parallelism: 8
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: envelope
          image: swarmlight:latest
          command:
            - swarmlight
            - envelope
            - /opt/swarmlight/assets/shows/record_16k.toml
            - --wind-at
            - "10"
            - --turbulence
            - light
            - --seeds
            - "20"
            - --out
            - /data/envelope
            - --chunk
            - "1"
            - --quiet
          resources:
            requests:
              cpu: "16"
              memory: 32Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: swarmlight-envelope
