apiVersion: 1
providers:
  - name: mmst
    folder: MMST
    type: file
    options:
      path: /var/lib/grafana/dashboards
