#!/usr/bin/env python3
# 60 clients ask for a 10,000-point /track and never read it; RSS of the server while they wait
# and after they close. Usage: track_rss.py PORT PID
import json, socket, sys, time, http.client
port, pid = int(sys.argv[1]), int(sys.argv[2])
def rss_mb():
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS"): return int(line.split()[1]) / 1024
c = http.client.HTTPConnection("127.0.0.1", port)
c.request("PUT", "/v1/sessions/mem", "{}", {"Content-Type": "application/json"}); c.getresponse().read()
for seq in range(1100):
    t0 = seq * 1_000_000_000
    acc = [[t0 + i * 20_000_000, 0.1, 0.2, 9.81 + (1.5 if i % 25 < 5 else 0)] for i in range(50)]
    gyr = [[t0 + i * 20_000_000 + 1000, 0.0, 0.0, 0.01] for i in range(50)]
    c.request("POST", "/v1/sessions/mem/batches", json.dumps({"seq": seq, "accelerometer": acc, "gyroscope": gyr}),
              {"Content-Type": "application/json"})
    r = c.getresponse(); r.read(); assert r.status == 200, r.status
c.request("GET", "/v1/sessions/mem/track?limit=10000"); r = c.getresponse(); body = r.read()
print("track points", len(json.loads(body)["points"]), "bytes", len(body))
print("RSS before %.0f MB" % rss_mb())
socks = []
for _ in range(60):
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.sendall(b"GET /v1/sessions/mem/track?limit=10000 HTTP/1.1\r\nHost: x\r\n\r\n")
    socks.append(s)
time.sleep(4); print("RSS with 60 unread /track responses %.0f MB" % rss_mb())
for s in socks: s.close()
time.sleep(4); print("RSS after they close %.0f MB" % rss_mb())
