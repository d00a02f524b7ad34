# Headless: gives every replica a stable name (pedonav-0.pedonav, pedonav-1.pedonav, ...), which
# the proxy hashes sessions onto (deploy/nginx/pedonav.conf). Names resolve before the pods are
# ready, so the proxy can start first; it answers 502 for a replica that is not up yet.
apiVersion: v1
kind: Service
metadata:
  name: pedonav
  labels:
    app.kubernetes.io/name: pedonav
spec:
  clusterIP: None
  publishNotReadyAddresses: true
  selector:
    app.kubernetes.io/name: pedonav
  ports:
    - name: http
      port: 8080
      targetPort: http
---
# One address for the ready replicas, for what does not belong to a session: Prometheus scraping
# /metrics, or all traffic when the StatefulSet runs a single replica. With more than one replica,
# session traffic must go through the proxy: this Service spreads requests without regard to the
# session, and a session lives on one replica only.
apiVersion: v1
kind: Service
metadata:
  name: pedonav-http
  labels:
    app.kubernetes.io/name: pedonav
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: pedonav
  ports:
    - name: http
      port: 8080
      targetPort: http
