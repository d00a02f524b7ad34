# The API keys, one id:key a line (keys of 16 characters or more). The placeholder below is
# deliberately too short: pedonav refuses to start until it is replaced, e.g.
#   kubectl create secret generic pedonav-api-keys \
#     --from-literal=api-keys="app:$(openssl rand -hex 24)" --dry-run=client -o yaml | kubectl apply -f -
apiVersion: v1
kind: Secret
metadata:
  name: pedonav-api-keys
  labels:
    app.kubernetes.io/name: pedonav
type: Opaque
stringData:
  api-keys: |
    app:CHANGE-ME
