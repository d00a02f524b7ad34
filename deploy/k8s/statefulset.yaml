# pedonav replicas, each with its own SQLite database on its own volume (a session lives on one
# replica; deploy/nginx/pedonav.conf routes to it). Use a block-backed ReadWriteOnce storage class:
# SQLite's WAL needs the file on a local filesystem, not NFS.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: pedonav
  labels:
    app.kubernetes.io/name: pedonav
spec:
  serviceName: pedonav
  replicas: 3
  podManagementPolicy: Parallel
  selector:
    matchLabels:
      app.kubernetes.io/name: pedonav
  template:
    metadata:
      labels:
        app.kubernetes.io/name: pedonav
    spec:
      # SIGTERM first: in-flight requests finish and their batches commit; then SIGKILL.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: pedonav
          image: registry.example.com/pedonav:0.1.0
          # The image's defaults: PEDONAV_HOST=0.0.0.0, PEDONAV_PORT=8080, PEDONAV_DB=/data/pedonav.db.
          env:
            - name: PEDONAV_API_KEYS_FILE
              value: /etc/pedonav/api-keys
          ports:
            - name: http
              containerPort: 8080
          # Replaying stored sessions can take a while after a restart: liveness waits for startup.
          startupProbe:
            httpGet:
              path: /livez
              port: http
            periodSeconds: 5
            failureThreshold: 60
          livenessProbe:
            httpGet:
              path: /livez
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          # /readyz checks that the database answers; a replica that fails it gets no traffic.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: data
              mountPath: /data
            - name: api-keys
              mountPath: /etc/pedonav
              readOnly: true
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: api-keys
          secret:
            secretName: pedonav-api-keys
            defaultMode: 0440
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
  volumeClaimTemplates:
    - metadata:
        name: data
        labels:
          app.kubernetes.io/name: pedonav
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 10Gi
