#!/usr/bin/python3
"""fgm-archive --l2-tree ROOT: the daily L2 tree served read-only at /themis/
(issue 36 step 5), over real sockets on 127.0.0.1, from real files in a temp
dir (one a real CDF written by tests/support/cdf_py.py, the others bytes named
like the mission's files).

Checked against RFC 9110 and against what the two SPEDAS downloaders do
(read from their sources; neither is installed here, so their requests and
their parsing of the index are redone here step by step):
- pyspedas (spedas/pyspedas pyspedas/utilities/download.py): GETs the
  directory url_base with User-Agent "pySPEDAS <version>", feeds the body to an
  html.parser.HTMLParser keeping each <a href>'s part after its last '/',
  fnmatch-filters the links with the daily name (..._v??.cdf), takes the
  last sorted match, then GETs url_base + name, with If-Modified-Since (the
  local copy's mtime, "%a, %d %b %Y %H:%M:%S GMT") when it has one, and takes
  200 (download) or 304 (current); 503 is retried.
- IDL SPEDAS (spedas/bleeding_edge spd_download_expand.pro and
  spd_download_extract.pro): the index line by line through the regex
  <a [^>^<]*href="([^"^*^?]*)"[^<^>]*>, each link cut to its last segment,
  links to a parent dropped; then the file with User-Agent "SPEDAS IDL/..."
  and If-Modified-Since. file_http_copy.pro's older reader takes what
  follows '<a href="' up to '">'.
The oracle is always the file on disk and Python's own parsers (html.parser,
email.utils), never the server's.

usage: FGMCAL_BUILD=build/release test_tree_http.py [TestClass.test_name]
"""
import email.utils
import fnmatch
import gzip
import html.parser
import http.client
import os
import re
import select
import socket
import sys
import time
import unittest
import urllib.parse

sys.path.insert(0, os.path.dirname(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "support"))
import archivetest as at  # noqa: E402
import cdf_py  # noqa: E402

YEAR_DIR = "/themis/tha/l2/fgm/2008/"
CDF_NAME = "tha_l2_fgm_20080101_v01.cdf"
BIN_NAME = "tha_l2_fgm_20080102_v01.cdf"
ODD_NAME = 'odd name&<>".cdf'  # needs both HTML escaping and percent-encoding


class Hrefs(html.parser.HTMLParser):
    """Every <a href> of a page, entities resolved (as any browser reads it)."""

    def __init__(self):
        super().__init__()
        self.hrefs = []

    def handle_starttag(self, tag, attrs):
        if tag == "a":
            self.hrefs += [v for k, v in attrs if k == "href"]


def hrefs(body):
    p = Hrefs()
    p.feed(body.decode())
    return p.hrefs


def pyspedas_links(body):
    """pyspedas's reading of an index: each href's part after its last '/'."""
    return [h.split("/")[-1] if "/" in h else h for h in hrefs(body)]


def idl_links(body, current):
    """spd_download_extract(/relative, /normal, no_parent_links=current), line by line."""
    out = []
    for line in body.decode().splitlines():
        for link in re.findall(r'<a [^>^<]*href="([^"^*^?]*)"[^<^>]*>', line, re.I):
            if link and re.search(re.escape(link) + r"[^/]+/$", "/" + re.sub(r"^https?://[^/]+/", "", current)):
                continue  # a parent link
            m = re.search(r"/[^/]+/?$", link)
            out.append(link[m.start() + 1:] if m else link)
    return [x for x in out if x]


class TreeTest(at.ArchiveTestCase):
    PREFIX = "fgm-archive-tree-"

    def setUp(self):
        super().setUp()
        self.root = os.path.join(self.tmp, "tree")
        year = os.path.join(self.root, "tha", "l2", "fgm", "2008")
        os.makedirs(year)
        os.makedirs(os.path.join(self.root, "thb", "l2", "fgm", "2008"))
        w = cdf_py.Writer()
        self.times = [1199145600.0 + i / 4 for i in range(64)]
        w.var("tha_fgs_gse", cdf_py.CDF_DOUBLE, [3], [[i * 0.5, -i * 0.25, 7.0] for i in range(64)])
        w.var("tha_fgs_time", cdf_py.CDF_DOUBLE, [], [[t] for t in self.times])
        w.write(os.path.join(year, CDF_NAME))
        self.bin = bytes((i * 7 + i // 251) & 255 for i in range(300_000))
        self.put(os.path.join(year, BIN_NAME), self.bin)
        self.put(os.path.join(year, ODD_NAME), b"odd\n")
        self.put(os.path.join(year, "tha_l2_fgm_20080103_v01.cdf.part"), b"half written")
        self.put(os.path.join(year, ".hidden.cdf"), b"dot file")
        self.put(os.path.join(self.root, "thb", "l2", "fgm", "2008", "thb_l2_fgm_20080101_v01.cdf"), b"thb\n")
        outside = os.path.join(self.tmp, "outside")
        os.makedirs(outside)
        self.secret = b"SECRET outside the tree\n"
        self.put(os.path.join(outside, "secret.cdf"), self.secret)
        self.put(os.path.join(self.tmp, "secret.cdf"), self.secret)
        os.symlink(os.path.join(outside, "secret.cdf"), os.path.join(year, "link_out.cdf"))
        os.symlink(outside, os.path.join(self.root, "tha", "l2", "fgm", "escape"))
        self.year = year

    def put(self, path, data):
        with open(path, "wb") as f:
            f.write(data)

    def start(self, *extra, tree=True):
        inp = f"ipc://{self.tmp}/feed"
        return self.archive(inp, *(("--l2-tree", self.root) if tree else ()), *extra)

    def file(self, name):
        with open(os.path.join(self.year, name), "rb") as f:
            return f.read()


class TreeIndex(TreeTest):
    def test_year_index_links(self):
        a = self.start()
        st, h, body = a.get(YEAR_DIR)
        self.assertEqual(st, 200)
        self.assertTrue(h["content-type"].startswith("text/html"), h)
        links = hrefs(body)
        # The parent as an absolute path, then every served entry sorted; no
        # .part, no dot-file, no symlink (in or out).
        self.assertEqual(links, ["/themis/tha/l2/fgm/", "odd%20name%26%3C%3E%22.cdf", CDF_NAME, BIN_NAME])
        self.assertIn("&lt;&gt;&quot;", body.decode())  # the name's text, escaped
        # Every link leads somewhere that answers 200, resolved as a client does.
        for link in links:
            path = urllib.parse.urljoin(YEAR_DIR, link)
            st, _, got = a.get(path)
            self.assertEqual(st, 200, path)
        self.assertEqual(a.get(YEAR_DIR + "odd%20name%26%3C%3E%22.cdf")[2], b"odd\n")

    def test_upper_indexes(self):
        a = self.start()
        st, _, body = a.get("/themis/")
        self.assertEqual((st, hrefs(body)), (200, ["tha/", "thb/"]))  # the root: no parent link
        st, _, body = a.get("/themis/tha/l2/fgm/")
        self.assertEqual((st, hrefs(body)), (200, ["/themis/tha/l2/", "2008/"]))  # "escape" is a symlink
        st, h, body = a.get("/themis/tha/l2/fgm/", method="HEAD")
        self.assertEqual((st, body), (200, b""))
        self.assertTrue(h["content-type"].startswith("text/html"))

    def test_pyspedas_and_idl_read_the_index(self):
        a = self.start()
        url_base = f"http://127.0.0.1:{a.port}{YEAR_DIR}"
        st, h, body = a.get(YEAR_DIR, headers={"User-Agent": "pySPEDAS bleeding edge",
                                               "Accept-Encoding": "gzip, deflate", "Accept": "*/*"})
        self.assertEqual(st, 200)
        if h.get("content-encoding") == "gzip":  # as requests undoes it
            body = gzip.decompress(body)
        wanted = "tha_l2_fgm_20080101_v??.cdf"
        self.assertEqual(sorted(fnmatch.filter(pyspedas_links(body), wanted))[-1:], [CDF_NAME])
        self.assertEqual(fnmatch.filter(idl_links(body, url_base), wanted), [CDF_NAME])
        self.assertNotIn("/themis/tha/l2/fgm/", idl_links(body, url_base))
        # file_http_copy.pro's reader: '<a href="' up to '">', absolute links left out.
        old = [ln[ln.find('<a href="') + 9:ln.find('">', ln.find('<a href="'))] for ln in body.decode().splitlines()
               if '<a href="' in ln]
        self.assertEqual([x for x in old if not x.startswith("/")], hrefs(body)[1:])

        # The file as pyspedas fetches it, then saved and opened as a CDF (its check_downloaded_file).
        local = os.path.join(self.tmp, "local", CDF_NAME)
        os.makedirs(os.path.dirname(local))
        st, h, data = a.get(YEAR_DIR + CDF_NAME, headers={"User-Agent": "pySPEDAS bleeding edge"})
        self.assertEqual(st, 200)
        self.put(local, data)
        r = cdf_py.Reader(local)
        self.assertEqual(r.values("tha_fgs_time"), self.times)
        # The next load: If-Modified-Since of the local copy's mtime, as pyspedas formats it.
        ims = time.strftime("%a, %d %b %Y %H:%M:%S GMT", time.gmtime(os.path.getmtime(local)))
        st, _, data = a.get(YEAR_DIR + CDF_NAME, headers={"User-Agent": "pySPEDAS bleeding edge",
                                                          "If-Modified-Since": ims})
        self.assertEqual((st, data), (304, b""))
        st, _, data = a.get(YEAR_DIR + CDF_NAME, headers={"User-Agent": "SPEDAS IDL/8.9 (linux x86_64)",
                                                          "If-Modified-Since": ims})
        self.assertEqual((st, data), (304, b""))


class TreeFiles(TreeTest):
    def test_whole_file_headers(self):
        a = self.start()
        path = os.path.join(self.year, BIN_NAME)
        st, h, body = a.get(YEAR_DIR + BIN_NAME)
        self.assertEqual(st, 200)
        self.assertEqual(int(h["content-length"]), os.path.getsize(path))
        self.assertEqual(body, self.bin)
        self.assertEqual(h["content-type"], "application/x-cdf")
        self.assertEqual(h["accept-ranges"], "bytes")
        self.assertRegex(h["etag"], r'^"[!#-~]+"$')  # strong: no W/
        self.assertEqual(h["last-modified"], email.utils.formatdate(int(os.stat(path).st_mtime), usegmt=True))
        self.assertIn("date", h)
        st2, h2, _ = a.get(YEAR_DIR + BIN_NAME)
        self.assertEqual((h2["etag"], h2["last-modified"]), (h["etag"], h["last-modified"]))
        st, hh, body = a.get(YEAR_DIR + BIN_NAME, method="HEAD")
        self.assertEqual((st, body), (200, b""))
        for k in ("content-length", "etag", "last-modified", "content-type", "accept-ranges"):
            self.assertEqual(hh[k], h[k], k)
        st, h, body = a.get(YEAR_DIR + CDF_NAME)
        self.assertEqual((int(h["content-length"]), body), (len(self.file(CDF_NAME)), self.file(CDF_NAME)))

    def test_conditional_requests(self):
        a = self.start()
        p = YEAR_DIR + BIN_NAME
        old = time.time() - 100  # so that the next version is later, and not clamped to the server's clock
        os.utime(os.path.join(self.year, BIN_NAME), (old, old))
        _, h, _ = a.get(p)
        etag, lm = h["etag"], h["last-modified"]
        mtime = email.utils.parsedate_to_datetime(lm).timestamp()

        def status(**hdrs):
            st, got, body = a.get(p, headers={k.replace("_", "-"): v for k, v in hdrs.items()})
            if st == 304:
                self.assertEqual(body, b"")
                self.assertEqual((got["etag"], got["last-modified"]), (etag, lm))
            return st

        self.assertEqual(status(If_Modified_Since=lm), 304)
        self.assertEqual(status(If_Modified_Since=email.utils.formatdate(mtime + 3600, usegmt=True)), 304)
        self.assertEqual(status(If_Modified_Since=email.utils.formatdate(mtime - 1, usegmt=True)), 200)
        rfc850 = time.strftime("%A, %d-%b-%y %H:%M:%S GMT", time.gmtime(mtime))
        asctime = time.strftime("%a %b %e %H:%M:%S %Y", time.gmtime(mtime))
        self.assertEqual(status(If_Modified_Since=rfc850), 304)
        self.assertEqual(status(If_Modified_Since=asctime), 304)
        self.assertEqual(status(If_Modified_Since="yesterday"), 200)  # not a date: ignored
        self.assertEqual(status(If_None_Match=etag), 304)
        self.assertEqual(status(If_None_Match=f'"other", {etag}'), 304)
        self.assertEqual(status(If_None_Match="W/" + etag), 304)  # If-None-Match compares weakly
        self.assertEqual(status(If_None_Match="*"), 304)
        # If-None-Match decides alone: a stale tag with a later If-Modified-Since is 200.
        self.assertEqual(status(If_None_Match='"stale"', If_Modified_Since=lm), 200)
        self.assertEqual(status(If_Match='"stale"'), 412)
        self.assertEqual(status(If_Match=etag), 200)
        self.assertEqual(status(If_Unmodified_Since=email.utils.formatdate(mtime - 10, usegmt=True)), 412)
        # A new version renamed into place: new ETag, and the old validators now get it.
        new = os.path.join(self.year, BIN_NAME + ".part")
        self.put(new, b"version two")
        os.rename(new, os.path.join(self.year, BIN_NAME))
        self.assertEqual(status(If_Modified_Since=lm), 200)
        st, h2, body = a.get(p, headers={"If-None-Match": etag})
        self.assertEqual((st, body), (200, b"version two"))
        self.assertNotEqual(h2["etag"], etag)

    def test_ranges(self):
        a = self.start()
        p, n, data = YEAR_DIR + BIN_NAME, len(self.bin), self.bin

        def get(rng, more=None):
            return a.get(p, headers={"Range": rng, **(more or {})})

        for rng, first, last in (("bytes=10-99", 10, 99), ("bytes=1000-", 1000, n - 1), ("bytes=-100", n - 100, n - 1),
                                 (f"bytes=0-{10**30}", 0, n - 1), (f"bytes={n - 1}-{n + 5}", n - 1, n - 1),
                                 ("BYTES = 5-5", 5, 5), (f"bytes=-{n + 10}", 0, n - 1)):
            st, h, body = get(rng)
            self.assertEqual(st, 206, rng)
            self.assertEqual(h["content-range"], f"bytes {first}-{last}/{n}", rng)
            self.assertEqual(int(h["content-length"]), last - first + 1, rng)
            self.assertEqual(body, data[first:last + 1], rng)
        for rng in (f"bytes={n}-", f"bytes={n + 100}-{n + 200}", "bytes=-0"):
            st, h, _ = get(rng)
            self.assertEqual((st, h.get("content-range")), (416, f"bytes */{n}"), rng)
        # Ignored (whole file, 200): several ranges, a reversed one, another unit, garbage.
        for rng in ("bytes=0-1,5-6", "bytes=5-2", "items=0-1", "bytes=a-b", "bytes=1-2-3"):
            st, h, body = get(rng)
            self.assertEqual((st, body == data, "content-range" in h), (200, True, False), rng)
        _, h, _ = a.get(p)
        self.assertEqual(get("bytes=0-3", {"If-Range": h["etag"]})[0], 206)
        self.assertEqual(get("bytes=0-3", {"If-Range": h["last-modified"]})[0], 206)
        st, _, body = get("bytes=0-3", {"If-Range": '"old"'})
        self.assertEqual((st, body), (200, data))
        st, h, body = a.get(p, headers={"Range": "bytes=0-3"}, method="HEAD")  # ranges are for GET
        self.assertEqual((st, int(h["content-length"]), body), (200, n, b""))


class TreeRefusals(TreeTest):
    def test_paths_outside_or_hidden_are_404(self):
        a = self.start()
        bad = ["/themis/../secret.cdf", "/themis/tha/../../secret.cdf", "/themis/%2e%2e/secret.cdf",
               "/themis/%2E%2E%2Fsecret.cdf", "/themis/tha/%2e%2e/%2e%2e/secret.cdf", "/themis/.%2e/secret.cdf",
               "/themis/..%2fsecret.cdf", "/themis/%2e%2e%2f%2e%2e%2fsecret.cdf", "/themis/%252e%252e/secret.cdf",
               "/themis/tha/l2/fgm/2008/link_out.cdf", "/themis/tha/l2/fgm/escape/secret.cdf",
               "/themis/tha/l2/fgm/escape/",
               "/themis/tha%5c..%5c..%5csecret.cdf", "/themis/tha\\..\\..\\secret.cdf", "/themis//tha/l2/fgm/2008/",
               YEAR_DIR + "/" + CDF_NAME, YEAR_DIR + "tha_l2_fgm_20080103_v01.cdf.part", YEAR_DIR + ".hidden.cdf",
               YEAR_DIR + "./" + CDF_NAME, YEAR_DIR + CDF_NAME + "/", YEAR_DIR + "%zz", "/themis/nothing/",
               "/themisx/", "/themis%2e%2e/secret.cdf"]
        for path in bad:
            st, _, body = a.get(path)
            self.assertEqual(st, 404, path)
            self.assertNotIn(b"SECRET", body, path)
        # A decoded NUL (or CR, LF) is refused before any route (issue 38).
        for path in (YEAR_DIR + CDF_NAME + "%00", YEAR_DIR + "%00" + CDF_NAME):
            st, _, body = a.get(path)
            self.assertEqual(st, 400, path)
            self.assertNotIn(b"SECRET", body, path)
        # The same names without the trick are served: the refusals are the trick's.
        self.assertEqual(a.get(YEAR_DIR + CDF_NAME)[0], 200)
        self.assertEqual(a.get("/themis/tha/l2/fgm/2008/%74ha_l2_fgm_20080101_v01.cdf")[2], self.file(CDF_NAME))

    def test_directory_without_slash_is_301(self):
        a = self.start()
        st, h, _ = a.get("/themis/tha/l2/fgm/2008")
        self.assertEqual((st, h.get("location")), (301, YEAR_DIR))
        st, h, _ = a.get("/themis")
        self.assertEqual((st, h.get("location")), (301, "/themis/"))
        # A name holding CR LF cannot split the header: a decoded CR or LF is
        # refused before any route (issue 38), so no Location is built from it.
        os.makedirs(os.path.join(self.root, "bad\r\nX-Injected: 1"))
        st, h, _ = a.get("/themis/bad%0D%0AX-Injected:%201")
        self.assertEqual((st, h.get("location")), (400, None))
        self.assertNotIn("x-injected", h)
        # Other bytes a path may hold are encoded in the Location.
        os.makedirs(os.path.join(self.root, 'odd "name"'))
        st, h, _ = a.get("/themis/odd%20%22name%22")
        self.assertEqual((st, h.get("location")), (301, "/themis/odd%20%22name%22/"))

    def test_not_served_without_the_flag(self):
        a = self.start(tree=False)
        self.assertEqual(a.get("/themis/")[0], 404)
        self.assertEqual(a.get(YEAR_DIR + CDF_NAME)[0], 404)


class TreeLive(TreeTest):
    def test_rename_during_a_download_gives_one_whole_version(self):
        a = self.start()
        big = os.path.join(self.year, "tha_l2_fgm_20080105_v01.cdf")
        v1 = bytes(range(256)) * (32 * 4096)  # 32 MiB
        self.put(big, v1)
        s = socket.socket()
        # A fixed receive window (no autotuning up to tcp_rmem's 32 MiB): with
        # the sender's at most 4 MiB (tcp_wmem) the server holds the file
        # half-sent while the test does not read; large enough not to stall
        # on delayed ACKs once it reads again.
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 256 * 1024)
        s.connect(("127.0.0.1", a.port))
        s.settimeout(30)
        s.sendall(f"GET {YEAR_DIR}tha_l2_fgm_20080105_v01.cdf HTTP/1.1\r\nHost: x\r\n\r\n".encode())
        got = b""
        while b"\r\n\r\n" not in got:
            got += s.recv(4096)
        head, body = got.split(b"\r\n\r\n", 1)
        length = int(re.search(rb"Content-Length: (\d+)", head).group(1))
        self.assertEqual(length, len(v1))
        time.sleep(0.3)  # the server is blocked in the middle of the file
        part = big + ".part"
        self.put(part, b"\xee" * (len(v1) // 2))  # the next version, written aside then renamed in
        os.rename(part, big)
        while len(body) < length:
            chunk = s.recv(1 << 20)
            if not chunk:
                break
            body += chunk
        s.close()
        self.assertEqual(len(body), len(v1))
        self.assertTrue(body == v1, "the download mixed two versions")
        st, h, now = a.get(YEAR_DIR + "tha_l2_fgm_20080105_v01.cdf")
        self.assertEqual((st, len(now), now[:1]), (200, len(v1) // 2, b"\xee"))

    def test_hapi_alongside_and_limits(self):
        a = self.start("--http-max-per-peer", "3")
        pub = at.FramePublisher(self.ctx, f"ipc://{self.tmp}/feed")
        try:
            pub.wait_subscriber()
            for k in range(5):
                pub.send(at.ssl_frame(seq=k, t0=1.7e9 + k))
            self.assertTrue(a.wait_frames("tha_fgh_ssl", 5))
            self.assertEqual(a.get("/hapi/info?id=tha_fgh_ssl")[0], 200)
            self.assertEqual(a.get(YEAR_DIR + CDF_NAME)[2], self.file(CDF_NAME))
            self.assertEqual(a.get("/hapi/capabilities")[0], 200)
            # The front end's per-peer limit holds for the tree too. A held
            # connection refused (the server had not yet seen an earlier one
            # close) has an answer to read: it is replaced.
            held = []
            for _ in range(30):
                if len(held) == 3:
                    break
                h = socket.create_connection(("127.0.0.1", a.port))
                time.sleep(0.1)
                if select.select([h], [], [], 0)[0]:
                    h.close()
                else:
                    held.append(h)
            self.assertEqual(len(held), 3)
            c = http.client.HTTPConnection("127.0.0.1", a.port, timeout=10)
            try:
                c.request("GET", YEAR_DIR + CDF_NAME)
                r = c.getresponse()
                self.assertEqual((r.status, r.getheader("Retry-After") is not None), (503, True))
            finally:
                c.close()
                for h in held:
                    h.close()
        finally:
            pub.close()


if __name__ == "__main__":
    unittest.main()
