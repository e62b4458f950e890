# Two Services: a ClusterIP one for clients that balance per connection (and for kubectl
# port-forward), and a headless one whose DNS name resolves to every ready pod, for the client
# library's round robin over DNS results (client/client.h: target "dns:///mmst-server-headless:50051").
apiVersion: v1
kind: Service
metadata:
  name: mmst-server
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: metrics
      port: 9090
      targetPort: metrics
---
apiVersion: v1
kind: Service
metadata:
  name: mmst-server-headless
  labels:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: mmst
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
