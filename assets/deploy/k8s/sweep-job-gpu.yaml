# A swarmlight sweep on GPU nodes as a Kubernetes Indexed Job: sweep-job.yaml with one GPU a
# pod (a nvidia.com/gpu limit, served by NVIDIA's device plugin) and `sweep --backend gpu`,
# so the runs of pod k's slice fly on its GPU one after another. completions =
# ceil(runs / CHUNK). Collect afterwards from any pod or machine that mounts the volume:
#   swarmlight sweep --collect /data/sweep
#
# wgpu reaches the GPU through Vulkan: the image needs the Vulkan loader, and the NVIDIA
# container toolkit mounts the driver's Vulkan ICD only when the "graphics" capability is
# asked for (NVIDIA_DRIVER_CAPABILITIES below). E.g.
#   FROM debian:bookworm-slim
#   RUN apt-get update && apt-get install -y libvulkan1 && rm -rf /var/lib/apt/lists/*
#   COPY target/release/swarmlight /usr/local/bin/
#   COPY assets /opt/swarmlight/assets
# A pod without a usable GPU fails its runs with "no GPU adapter" in each run folder's
# error.txt (and exits 1, so the Job retries the index).
apiVersion: batch/v1
kind: Job
metadata:
  name: swarmlight-sweep-gpu
spec:
  completionMode: Indexed
  completions: 15          # runs / CHUNK (the windy demo sweep: 60 runs, CHUNK 4)
  parallelism: 4           # pods at once: at most the GPUs the cluster lends
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: swarmlight:latest
          env:
            - name: NVIDIA_DRIVER_CAPABILITIES
              value: compute,graphics,utility
          command:
            - swarmlight
            - sweep
            - /opt/swarmlight/assets/sweeps/windy_demo.toml
            - --out
            - /data/sweep
            - --chunk
            - "4"
            - --backend
            - gpu
            - --jobs
            - "1"
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: swarmlight-sweep
