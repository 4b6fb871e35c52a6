"""fgm-archive: the archive and its HAPI 3.3 server, end to end.

Each case publishes SslFrames it built itself (the oracle) to a running
fgm-archive, or drives fgmcald + a recorder, and checks the HAPI responses
field by field against hapi-3.3.0/HAPI-data-access-spec-3.3.0.md.
"""
import gzip
import json
import math
import os
import socket
import sqlite3
import struct
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
import archivetest as at  # noqa: E402

T0 = 1_800_000_000.0  # 2027-01-15T08:00:00Z
N = 128


def rows_csv(body):
    return [r.split(",") for r in body.decode().splitlines() if r and not r.startswith("#")]


class HapiTest(at.ArchiveTestCase):
    def start(self, *extra, frames=None):
        self.pub = at.FramePublisher(self.ctx, f"ipc://{self.tmp}/out")
        self.a = self.archive(self.pub.endpoint, *extra)
        self.pub.wait_subscriber()
        self.sent = []
        for f in frames or []:
            self.publish(f)
        return self.a

    def publish(self, f):
        self.pub.send(f)
        self.sent.append(f)

    def standard_frames(self):
        # 10 frames of FGH, a sequence gap after frame 4 (and a 1 s hole in
        # time there), one frame all NaN (non-standard mode), one DSL frame.
        fs = []
        for k in range(10):
            seq = k if k < 5 else k + 1
            t0 = T0 + k + (1.0 if k >= 5 else 0.0)
            f = at.ssl_frame(seq=seq, t0=t0, flags=2 | (1 if k == 7 else 0), cal_version=1 + (k >= 8))
            if k == 7:
                for i in range(N):
                    f.bx[i] = f.by[i] = f.bz[i] = math.nan
            fs.append(f)
        fs.append(at.ssl_frame(seq=0, t0=T0, coords=1))
        return fs

    def expect_rows(self, frames, start_us, stop_us):
        out = []
        for f in frames:
            for i in range(len(f.bx)):
                us = at.sample_us(f.start_time, f.sample_rate, i)
                if start_us <= us < stop_us:
                    out.append((us, f.bx[i], f.by[i], f.bz[i], f.flags, f.cal_version))
        return sorted(out)

    def wait_stop(self, dataset, stop_iso, timeout=10):
        deadline = time.time() + timeout
        while time.time() < deadline:
            st, _, b = self.a.get(f"/hapi/info?dataset={dataset}")
            if st == 200 and json.loads(b)["sampleStopDate"] >= stop_iso:
                return
            time.sleep(0.05)
        self.fail(f"{dataset} never reached {stop_iso}")

    def test_values_in_every_format_equal_the_published_frames(self):
        a = self.start(frames=self.standard_frames())
        ssl = [f for f in self.sent if f.coordinates == 0]
        last = ssl[-1]
        stop_us = at.sample_us(last.start_time, last.sample_rate, N - 1) + 1
        self.wait_stop("tha_fgh_ssl", at.iso_us(stop_us - 1))
        start_us = at.sample_us(T0, 128.0, 0)
        want = self.expect_rows(ssl, start_us, stop_us)
        self.assertEqual(len(want), 10 * N)
        q = f"/hapi/data?dataset=tha_fgh_ssl&start={at.iso_us(start_us)}&stop={at.iso_us(stop_us)}"
        # binary: bit for bit
        st, h, body = a.get(q + "&format=binary")
        self.assertEqual((st, h["content-type"]), (200, "application/octet-stream"))
        rec = struct.Struct("<27s3dii")
        self.assertEqual(len(body), rec.size * len(want))
        for k, w in enumerate(want):
            t, bx, by, bz, flags, cal = rec.unpack_from(body, k * rec.size)
            self.assertEqual(t.decode(), at.iso_us(w[0]))
            got = struct.pack("<3d", bx, by, bz)
            self.assertEqual(got, struct.pack("<3d", *w[1:4]), f"record {k}")
            self.assertEqual((flags, cal), (w[4], w[5]))
        nan_rec = rec.unpack_from(body, 7 * N * rec.size)
        self.assertTrue(math.isnan(nan_rec[1]))
        self.assertEqual(struct.pack("<d", nan_rec[1])[7] & 0x7F, 0x7F)  # a quiet NaN (section 3.6.9)
        self.assertTrue(struct.pack("<d", nan_rec[1])[6] & 0x08)
        # CSV: every double round-trips
        st, h, body = a.get(q)
        self.assertEqual((st, h["content-type"]), (200, "text/csv"))
        rows = rows_csv(body)
        self.assertEqual(len(rows), len(want))
        for r, w in zip(rows, want):
            self.assertEqual(r[0], at.iso_us(w[0]))
            for s, v in zip(r[1:4], w[1:4]):
                if math.isnan(v):
                    self.assertEqual(s, "NaN")
                else:
                    self.assertEqual(float(s).hex(), v.hex())
            self.assertEqual((int(r[4]), int(r[5])), (w[4], w[5]))
        # JSON: the same, NaN as null
        st, h, body = a.get(q + "&format=json")
        self.assertEqual((st, h["content-type"]), (200, "application/json"))
        doc = json.loads(body)
        self.assertEqual(doc["status"], {"code": 1200, "message": "OK"})
        self.assertEqual(doc["format"], "json")
        self.assertEqual(len(doc["data"]), len(want))
        for r, w in zip(doc["data"], want):
            self.assertEqual(r[0], at.iso_us(w[0]))
            for v, e in zip(r[1], w[1:4]):
                self.assertTrue(v is None if math.isnan(e) else v == e)
            self.assertEqual(r[2:], [w[4], w[5]])
        # a subset of parameters, with the header: '#' lines, then Time and B only
        st, _, body = a.get(q + "&parameters=B&include=header")
        text = body.decode()
        head = "".join(line[1:] + "\n" for line in text.splitlines() if line.startswith("#"))
        self.assertTrue(all(line.startswith("#") for line in text.splitlines()[:3]))
        hdr = json.loads(head)
        self.assertEqual([p["name"] for p in hdr["parameters"]], ["Time", "B"])
        self.assertEqual(hdr["format"], "csv")
        self.assertEqual(len(rows_csv(body)[0]), 4)
        # the DSL dataset is its own
        st, _, body = a.get(f"/hapi/data?dataset=tha_fgh_dsl&start={at.iso_us(start_us)}"
                            f"&stop={at.iso_us(start_us + 10)}")
        self.assertEqual([float(x) for x in rows_csv(body)[0][1:4]],
                         [self.sent[-1].bx[0], self.sent[-1].by[0], self.sent[-1].bz[0]])

    def test_csv_of_many_blocks_comes_in_order(self):
        # CSV is formatted in blocks of 8192 samples, each in two halves on two
        # threads: 20 frames of 1024 (2.5 blocks) must come back as published.
        frames = [at.ssl_frame(seq=k, t0=T0 + 8 * k, n=1024) for k in range(20)]
        a = self.start(frames=frames)
        last = frames[-1]
        stop_us = at.sample_us(last.start_time, last.sample_rate, 1023) + 1
        self.wait_stop("tha_fgh_ssl", at.iso_us(stop_us - 1))
        start_us = at.sample_us(T0, 128.0, 0)
        want = self.expect_rows(frames, start_us, stop_us)
        self.assertEqual(len(want), 20 * 1024)
        st, _, body = a.get(f"/hapi/data?dataset=tha_fgh_ssl&start={at.iso_us(start_us)}&stop={at.iso_us(stop_us)}"
                            "&format=csv")
        self.assertEqual(st, 200)
        rows = rows_csv(body)
        self.assertEqual(len(rows), len(want))
        for k, (r, w) in enumerate(zip(rows, want)):
            self.assertEqual(r[0], at.iso_us(w[0]), f"row {k}")
            self.assertEqual([float(x).hex() for x in r[1:4]], [v.hex() for v in w[1:4]], f"row {k}")

    def test_metadata_endpoints_field_by_field(self):
        a = self.start(frames=self.standard_frames())
        self.wait_stop("tha_fgh_ssl", "2027")
        for path in ["/hapi/about", "/hapi/capabilities", "/hapi/catalog", "/hapi/info?dataset=tha_fgh_ssl"]:
            st, h, body = a.get(path)
            self.assertEqual(st, 200, path)
            self.assertEqual(h["content-type"], "application/json", path)
            self.assertIn("last-modified", h, path)
            self.assertRegex(h["last-modified"], r"^[A-Z][a-z]{2}, \d\d [A-Z][a-z]{2} \d{4} \d\d:\d\d:\d\d GMT$")
            self.assertEqual(h["access-control-allow-origin"], "*", path)
            doc = json.loads(body)
            self.assertEqual((doc["HAPI"], doc["status"]), ("3.3", {"code": 1200, "message": "OK"}), path)
        about = json.loads(a.get("/hapi/about")[2])
        for k in ["id", "title", "contact"]:
            self.assertTrue(about[k], k)
        # HAPI 3.3's about schema: a dataTest query names dataset, parameters, start and stop.
        self.assertEqual(set(about["dataTest"]["query"]), {"dataset", "parameters", "start", "stop"})
        caps = json.loads(a.get("/hapi/capabilities")[2])
        self.assertEqual(caps["outputFormats"], ["csv", "binary", "json"])
        cat = json.loads(a.get("/hapi/catalog")[2])
        self.assertEqual([d["id"] for d in cat["catalog"]], ["tha_fgh_dsl", "tha_fgh_ssl"])
        info = json.loads(a.get("/hapi/info?dataset=tha_fgh_ssl")[2])
        self.assertEqual(info["startDate"], at.iso_us(at.sample_us(T0, 128, 0)))
        self.assertEqual(info["sampleStopDate"], at.iso_us(round((T0 + 11) * 1e6)))  # last sample + 1/rate
        # Still receiving frames: stopDate is the end of the UT day after the newest sample's.
        live_stop = (math.floor((T0 + 11) / 86400) + 2) * 86400
        self.assertEqual(info["stopDate"], at.iso_us(round(live_stop * 1e6)))
        self.assertEqual(info["cadence"], "PT0.0078125S")
        p = info["parameters"]
        self.assertEqual([x["name"] for x in p], ["Time", "B", "flags", "cal_version"])
        self.assertEqual(p[0], {**p[0], "type": "isotime", "units": "UTC", "fill": None, "length": 27})
        self.assertEqual(p[1], {**p[1], "type": "double", "units": "nT", "fill": "NaN", "size": [3],
                                "coordinateSystemName": "SSL", "vectorComponents": ["x", "y", "z"]})
        self.assertNotIn("length", p[1])
        for x in p[2:]:
            self.assertEqual((x["type"], x["fill"]), ("integer", None))
        dsl = json.loads(a.get("/hapi/info?dataset=tha_fgh_dsl")[2])
        self.assertEqual(dsl["parameters"][1]["coordinateSystemName"], "DSL")
        sub = json.loads(a.get("/hapi/info?dataset=tha_fgh_ssl&parameters=cal_version")[2])
        self.assertEqual([x["name"] for x in sub["parameters"]], ["Time", "cal_version"])
        allc = json.loads(a.get("/hapi/catalog?depth=all")[2])
        self.assertEqual(allc["catalog"][1]["info"]["parameters"], p)
        self.assertNotIn("status", allc["catalog"][1]["info"])
        # 2.x names
        self.assertEqual(json.loads(a.get("/hapi/info?id=tha_fgh_ssl")[2])["parameters"], p)
        # trailing slash: 301 to the path without it, query kept
        st, h, _ = a.get("/hapi/info/?dataset=tha_fgh_ssl")
        self.assertEqual((st, h["location"]), (301, "/hapi/info?dataset=tha_fgh_ssl"))
        # only GET and HEAD
        self.assertEqual(a.get("/hapi/catalog", method="POST")[0], 405)
        st, h, body = a.get("/hapi/catalog", method="HEAD")
        self.assertEqual((st, body), (200, b""))
        # gzip when accepted (CSV and JSON), plain otherwise
        q = f"/hapi/data?dataset=tha_fgh_ssl&start={info['startDate']}&stop={info['stopDate']}"
        plain = a.get(q)[2]
        st, h, body = a.get(q, headers={"Accept-Encoding": "gzip"})
        self.assertEqual(h.get("content-encoding"), "gzip")
        self.assertEqual(gzip.decompress(body), plain)
        self.assertLess(len(body), len(plain) / 2)

    def test_a_growing_dataset_answers_up_to_now_and_a_quiet_one_only_to_its_newest_sample(self):
        a = self.start(frames=self.standard_frames())
        newest = at.iso_us(round((T0 + 11) * 1e6))
        self.wait_stop("tha_fgh_ssl", newest)
        # From inside the dataset to a minute past its newest sample: the data (HAPI 3.3 s.4.2, a future stopDate).
        q = f"/hapi/data?dataset=tha_fgh_ssl&start={at.iso_us(round((T0 + 10) * 1e6))}" \
            f"&stop={at.iso_us(round((T0 + 71) * 1e6))}"
        st, _, body = a.get(q)
        self.assertEqual(st, 200, body)
        last = [f for f in self.sent if f.coordinates == 0][-1]
        self.assertEqual([float(r[1]) for r in rows_csv(body)], list(last.bx))
        # A dataset whose last frame came over an hour ago is not growing: stopDate is its newest sample.
        self.assertEqual(a.stop(), 0)
        with sqlite3.connect(a.db) as db:
            db.execute("UPDATE datasets SET modified = modified - 7200")
        b = self.archive(self.pub.endpoint, db=a.db, name="b")
        info = json.loads(b.get("/hapi/info?dataset=tha_fgh_ssl")[2])
        self.assertEqual((info["stopDate"], info["sampleStopDate"]), (newest, newest))
        st, _, body = b.get(q)
        self.assertEqual((st, json.loads(body)["status"]["code"]), (400, 1405))
        self.assertIn(newest, json.loads(body)["status"]["message"])

    def test_error_codes_and_their_http_statuses(self):
        a = self.start(frames=self.standard_frames())
        self.wait_stop("tha_fgh_ssl", "2027")
        ok = "dataset=tha_fgh_ssl&start=2027-01-15T08:00:01Z&stop=2027-01-15T08:00:02Z"
        cases = [
            ("/hapi/nosuch", 1400, 400),
            ("/hapi/data?start=2027-01-15T08:00:01Z&stop=2027-01-15T08:00:02Z", 1400, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&stop=2027-01-15T08:00:02Z", 1400, 400),
            ("/hapi/data?" + ok + "&dataset=thb_fgh_ssl", 1400, 400),
            ("/hapi/data?" + ok + "&id=tha_fgh_ssl", 1400, 400),
            ("/hapi/data?" + ok + "&averagingInterval=5s", 1401, 400),
            ("/hapi/catalog?x=1", 1401, 400),
            ("/hapi/about?x=1", 1401, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=2027-13-15Z&stop=2027-01-15T08:00:02Z", 1402, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=yesterday&stop=2027-01-15T08:00:02Z", 1402, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:01Z&stop=2027-02-30Z", 1403, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:01Z&stop=2027-01-15T08:00:01Z", 1404, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:02Z&stop=2027-01-15T08:00:01Z", 1404, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T07:00:00Z&stop=2027-01-15T08:00:02Z", 1405, 400),
            ("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:01Z&stop=2027-01-17T00:00:00.001Z", 1405, 400),
            ("/hapi/data?dataset=thb_fgh_ssl&start=2027-01-15T08:00:01Z&stop=2027-01-15T08:00:02Z", 1406, 404),
            ("/hapi/info?dataset=nosuch", 1406, 404),
            ("/hapi/data?" + ok + "&parameters=Bx", 1407, 404),
            ("/hapi/info?dataset=tha_fgh_ssl&parameters=B,Bx", 1407, 404),
            ("/hapi/data?" + ok + "&format=cdf", 1409, 400),
            ("/hapi/data?" + ok + "&include=all", 1410, 400),
            ("/hapi/data?" + ok + "&parameters=flags,B", 1411, 400),
            ("/hapi/info?dataset=tha_fgh_ssl&parameters=B,B", 1411, 400),
            ("/hapi/info?dataset=tha_fgh_ssl&resolve_references=maybe", 1412, 400),
            ("/hapi/catalog?depth=some", 1413, 400),
        ]
        for path, code, http_code in cases:
            st, h, body = a.get(path + ("&format=csv" if "format" not in path and "data?" in path else ""))
            self.assertEqual(st, http_code, path)
            self.assertEqual(h["content-type"], "application/json", path)  # even for a CSV request
            doc = json.loads(body)
            self.assertEqual(doc["HAPI"], "3.3", path)
            self.assertEqual(doc["status"]["code"], code, f"{path}: {doc}")
            self.assertNotIn("yesterday", doc["status"]["message"])  # section 5.2: input never echoed
            # The default text clients (and the HAPI verifier) look for.
            self.assertTrue(doc["status"]["message"].startswith(f"HAPI error {code}: "), doc["status"])
        # 1408: a span above --max-request-days (here 0.5 s, set below)
        a2 = self.archive(self.pub.endpoint, "--max-request-days", str(0.5 / 86400), db=a.db, name="a2")
        st, _, body = a2.get("/hapi/data?" + ok)
        self.assertEqual((st, json.loads(body)["status"]["code"]), (400, 1408))
        st, _, body = a2.get("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:01Z&stop=2027-01-15T08:00:01.25Z")
        self.assertEqual(st, 200)
        self.assertEqual(len(rows_csv(body)), 32)

    def test_time_forms_and_ranges_select_exactly(self):
        a = self.start(frames=self.standard_frames())
        self.wait_stop("tha_fgh_ssl", "2027")
        ssl = [f for f in self.sent if f.coordinates == 0]

        def count(start, stop, extra=""):
            st, _, body = a.get(f"/hapi/data?dataset=tha_fgh_ssl&start={start}&stop={stop}{extra}")
            self.assertEqual(st, 200, (start, stop, body[:200]))
            return rows_csv(body)

        s1 = int(T0 + 1) * 1_000_000
        one = self.expect_rows(ssl, s1, s1 + 1_000_000)
        self.assertEqual(len(one), N)
        # day-of-year form, no trailing Z, fractional seconds, truncated forms: the same second
        for start, stop in [("2027-01-15T08:00:01Z", "2027-01-15T08:00:02Z"),
                            ("2027-015T08:00:01Z", "2027-015T08:00:02Z"),
                            ("2027-01-15T08:00:01", "2027-01-15T08:00:02"),
                            ("2027-01-15T08:00:01.000000000Z", "2027-01-15T08:00:01.999999999Z"),
                            ("2027-015T08:00:00.999999999Z", "2027-015T08:00:01.9999999Z")]:
            rows = count(start, stop)
            self.assertEqual([r[0] for r in rows], [at.iso_us(w[0]) for w in one], (start, stop))
        # an output time used as start keeps its sample; as stop excludes it (inclusive/exclusive)
        mid = at.iso_us(one[64][0])
        self.assertEqual(count(mid, "2027-01-15T08:00:02Z")[0][0], mid)
        self.assertEqual(count("2027-01-15T08:00:01Z", mid)[-1][0], at.iso_us(one[63][0]))
        # adjacent ranges concatenate to the whole, without overlap or hole
        whole = count("2027-01-15T08:00:00Z", "2027-01-15T08:00:11Z")
        parts = count("2027-01-15T08:00:00Z", mid) + count(mid, "2027-01-15T08:00:11Z")
        self.assertEqual(parts, whole)
        self.assertEqual(len(whole), 10 * N)
        # the hole in time (08:00:05 .. 08:00:06): 1201 in a header, empty body without one
        st, _, body = a.get("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:05.2Z&stop=2027-01-15T08:00:05.8Z")
        self.assertEqual((st, body), (200, b""))
        st, _, body = a.get("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:05.2Z"
                            "&stop=2027-01-15T08:00:05.8Z&format=json")
        doc = json.loads(body)
        self.assertEqual((doc["status"]["code"], doc["data"]), (1201, []))
        st, _, body = a.get("/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:05.2Z"
                            "&stop=2027-01-15T08:00:05.8Z&include=header")
        head = "".join(line[1:] + "\n" for line in body.decode().splitlines() if line.startswith("#"))
        self.assertEqual(json.loads(head)["status"]["code"], 1201)
        # an all-fill interval is served, not empty (section 3.7.6.4)
        rows = count("2027-01-15T08:00:08Z", "2027-01-15T08:00:08.5Z")
        self.assertEqual(len(rows), 64)
        self.assertTrue(all(r[1:4] == ["NaN"] * 3 for r in rows))
        # the 2.x names of the request parameters select the same samples
        st, _, body = a.get("/hapi/data?id=tha_fgh_ssl&time.min=2027-01-15T08:00:01Z&time.max=2027-01-15T08:00:02Z")
        self.assertEqual(rows_csv(body), count("2027-01-15T08:00:01Z", "2027-01-15T08:00:02Z"))

    def test_a_binary_stream_runs_on_its_request_thread_alone(self):
        # No thread is started for a request: caught mid-stream, with the client
        # not reading, fgm-archive has the threads it had before the request.
        a = self.start(frames=self.standard_frames())
        self.wait_stop("tha_fgh_ssl", "2027")
        q = "/hapi/data?dataset=tha_fgh_ssl&start=2027-01-15T08:00:00Z&stop=2027-01-15T08:00:11Z&format=binary"

        def tids():
            return set(os.listdir(f"/proc/{a.proc.pid}/task"))

        self.assertEqual(a.get(q)[0], 200)  # anything made once at the first request is made
        before = tids()
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        s.connect(("127.0.0.1", a.port))
        s.sendall(f"GET {q} HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        self.assertTrue(s.recv(4096).startswith(b"HTTP/1.1 200"))
        time.sleep(0.5)  # the stream now waits on a full socket
        during = tids()
        s.close()
        self.assertEqual(during, before)

    def test_binary_is_sized_and_selects_what_csv_selects(self):
        a = self.start(frames=self.standard_frames())
        self.wait_stop("tha_fgh_ssl", "2027")
        base = "/hapi/data?dataset=tha_fgh_ssl"

        def binary(start, stop, extra=""):
            st, h, body = a.get(f"{base}&start={start}&stop={stop}&format=binary{extra}")
            self.assertEqual(st, 200)
            # sized, not chunked: the length counted before the stream is the body's
            self.assertNotIn("transfer-encoding", h)
            self.assertEqual(int(h["content-length"]), len(body), (start, stop, extra))
            return h, body

        def csv_times(start, stop):
            st, h, body = a.get(f"{base}&start={start}&stop={stop}")
            self.assertEqual(h.get("transfer-encoding"), "chunked")  # text stays chunked
            return [r[0] for r in rows_csv(body)]

        mid = "2027-01-15T08:00:01.5078125Z"  # between two samples, inside a frame
        for start, stop in [("2027-01-15T08:00:00Z", "2027-01-15T08:00:11Z"), ("2027-01-15T08:00:01Z", mid),
                            (mid, "2027-01-15T08:00:09.25Z"), ("2027-01-15T08:00:04.9Z", "2027-01-15T08:00:06.1Z")]:
            _, body = binary(start, stop)
            times = [body[k:k + 27].decode() for k in range(0, len(body), 59)]
            self.assertEqual(len(body) % 59, 0)
            self.assertEqual(times, csv_times(start, stop), (start, stop))
        # subsets with B: each record is the full record's bytes of its parameters
        _, full = binary("2027-01-15T08:00:00Z", "2027-01-15T08:00:11Z")
        for params, keep in [("B", [(0, 51)]), ("B,flags", [(0, 55)]), ("B,cal_version", [(0, 51), (55, 59)]),
                             ("cal_version", [(0, 27), (55, 59)])]:
            _, sub = binary("2027-01-15T08:00:00Z", "2027-01-15T08:00:11Z", f"&parameters={params}")
            want = b"".join(full[k + a:k + b] for k in range(0, len(full), 59) for a, b in keep)
            self.assertEqual(sub, want, params)
        # a subset with the header: '#' lines, then records of Time and flags only
        _, body = binary("2027-01-15T08:00:01Z", mid, "&parameters=flags&include=header")
        lines = body.split(b"\n")
        head = b"".join(line[1:] + b"\n" for line in lines if line.startswith(b"#"))
        self.assertEqual([p["name"] for p in json.loads(head)["parameters"]], ["Time", "flags"])
        records = body[len(head) + head.count(b"\n"):]
        self.assertEqual(len(records), 31 * len(csv_times("2027-01-15T08:00:01Z", mid)))
        # no data: an empty sized body, 1201 in the status line
        h, body = binary("2027-01-15T08:00:05.2Z", "2027-01-15T08:00:05.8Z")
        self.assertEqual((body, h["content-length"]), (b"", "0"))
        # HEAD: the headers of the GET, no body
        q = f"{base}&start=2027-01-15T08:00:01Z&stop={mid}"
        st, h, body = a.get(q + "&format=binary", method="HEAD")
        self.assertEqual((st, body, int(h["content-length"])), (200, b"", 59 * len(csv_times("2027-01-15T08:00:01Z", mid))))
        st, h, body = a.get(q, method="HEAD")
        self.assertEqual((st, body, h.get("transfer-encoding"), h.get("content-length")), (200, b"", "chunked", None))

    def test_the_readme_reader_reads_a_dataset(self):
        frames = [at.ssl_frame(seq=k, t0=T0 + 4 * k, rate=4.0, n=16, datatype=0) for k in range(5)]
        a = self.start(frames=frames)
        self.wait_stop("tha_fgl_ssl", at.iso_us(round((T0 + 20) * 1e6)))
        readme = open(os.path.join(os.path.dirname(__file__), "..", "..", "README.md")).read()
        block = readme.split("Reading a dataset from Python")[1].split("```python\n")[1].split("```")[0]
        block = block.replace("127.0.0.1:7602", f"127.0.0.1:{a.port}")
        r = subprocess.run(["/usr/bin/python3", "-c", block], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertTrue(r.stdout.startswith(at.iso_us(round(T0 * 1e6))[:-1]), r.stdout)
        self.assertIn("-17.25", r.stdout)
        norms = [math.sqrt(x * x + y * y + z * z) for g in frames for x, y, z in zip(g.bx, g.by, g.bz)]
        self.assertAlmostEqual(float(r.stdout.split()[-1]), sum(norms) / len(norms), places=9)

    def test_sequence_gaps_are_stored_and_sigterm_commits(self):
        a = self.start(frames=self.standard_frames())
        self.wait_stop("tha_fgh_ssl", "2027")
        self.pub.close()
        self.assertEqual(a.stop(), 0)
        self.assertIn("stopped: received 11, stored 11 frames and 0 spin fits", a.text())
        db = sqlite3.connect(a.db)
        self.assertEqual(db.execute("PRAGMA integrity_check").fetchone()[0], "ok")
        self.assertEqual(db.execute("PRAGMA journal_mode").fetchone()[0], "wal")
        gaps = db.execute("SELECT after_sequence, next_sequence FROM gaps").fetchall()
        self.assertEqual(gaps, [(4, 6)])
        self.assertEqual(db.execute("SELECT count(*) FROM frames").fetchone()[0], 11)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1] + sys.argv[1:])
