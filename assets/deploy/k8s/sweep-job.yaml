# A swarmlight sweep as a Kubernetes Indexed Job: pod k gets JOB_COMPLETION_INDEX = k and
# flies slice k of the manifest into the shared volume (a finished run is skipped, so a
# retried pod resumes). completions = ceil(runs / CHUNK). Collect afterwards from any pod or
# machine that mounts the volume:  swarmlight sweep --collect /data/sweep
#
# The image is the release binary and the assets (see README "Sweeps"), e.g.
#   FROM debian:bookworm-slim
#   COPY target/release/swarmlight /usr/local/bin/
#   COPY assets /opt/swarmlight/assets
apiVersion: batch/v1
kind: Job
metadata:
  name: swarmlight-sweep
spec:
  completionMode: Indexed
  completions: 60          # runs / CHUNK (the windy demo sweep: 20 seeds x 3 winds)
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: swarmlight:latest
          command:
            - swarmlight
            - sweep
            - /opt/swarmlight/assets/sweeps/windy_demo.toml
            - --out
            - /data/sweep
            - --chunk
            - "1"
            - --jobs
            - "1"
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: swarmlight-sweep
