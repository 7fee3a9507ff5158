// The Chromium half of the wasm benchmarks: serves the repository over HTTP
// and opens a bench page (which sets window.benchReady once its wasm is
// loaded) in headless Chromium. `openInChromium` keeps the page open so that
// the caller can alternate its runs with native and Node ones;
// `benchInChromium` returns window.bench(...args) in one go.
import { chromium } from "playwright-core";
import fs from "node:fs";
import http from "node:http";
import path from "node:path";

const types = { ".html": "text/html", ".js": "text/javascript", ".mjs": "text/javascript", ".wasm": "application/wasm" };

export async function openInChromium(root, pagePath) {
  const server = http.createServer((req, res) => {
    const p = path.join(root, decodeURIComponent(new URL(req.url, "http://x").pathname));
    if (!p.startsWith(root) || !fs.existsSync(p)) { res.writeHead(404); res.end(); return; }
    res.writeHead(200, { "content-type": types[path.extname(p)] ?? "application/octet-stream" });
    fs.createReadStream(p).pipe(res);
  });
  await new Promise((r) => server.listen(0, "127.0.0.1", r));
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    args: ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
      "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"],
  });
  const close = async () => {
    await browser.close();
    server.close();
  };
  try {
    const page = await browser.newPage();
    await page.goto(`http://127.0.0.1:${server.address().port}/${pagePath}`);
    await page.waitForFunction(() => window.benchReady === true, null, { timeout: 60000 });
    return { page, close };
  } catch (e) {
    await close();
    throw e;
  }
}

export async function benchInChromium(root, pagePath, args) {
  const { page, close } = await openInChromium(root, pagePath);
  try {
    return await page.evaluate((a) => window.bench(...a), args);
  } finally {
    await close();
  }
}
