#!/usr/bin/env python3
# Peak RSS of the server over one gzip-compressed multipart upload to /recording whose part
# inflates to SIZE_MB of zeros. Usage: upload_rss.py PORT PID SIZE_MB
import gzip, http.client, sys, threading, time
port, pid, size_mb = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
def rss_mb():
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS"): return int(line.split()[1]) / 1024
c = http.client.HTTPConnection("127.0.0.1", port, timeout=300)
c.request("PUT", "/v1/sessions/up", "{}", {"Content-Type": "application/json"}); c.getresponse().read()
part = b"0" * (size_mb << 20)
body = (b"--b\r\nContent-Disposition: form-data; name=\"recording\"; filename=\"r.csv\"\r\n\r\n" +
        part + b"\r\n--b--\r\n")
wire = gzip.compress(body, 9)
peak = [rss_mb()]
done = [False]
def watch():
    while not done[0]:
        peak[0] = max(peak[0], rss_mb()); time.sleep(0.01)
threading.Thread(target=watch, daemon=True).start()
c.request("POST", "/v1/sessions/up/recording", wire,
          {"Content-Type": "multipart/form-data; boundary=b", "Content-Encoding": "gzip"})
r = c.getresponse(); answer = r.read()
done[0] = True
print("gzip %.2f MB on the wire, %d MB inflated: status %d, peak RSS %.0f MB (%s)" %
      (len(wire) / 1e6, size_mb, r.status, peak[0], answer[:90].decode(errors="replace")))
