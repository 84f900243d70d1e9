// Opens the page `facefactor export --html DIR` wrote in headless Chromium (three.js served from
// this folder's node_modules at /three/), presses play and waits for the run to end. Prints one
// JSON line: the page's duration and its run (the onset on the audio clock, per frame the audio
// clock and the animation time shown). With OUT_DIR set, saves a screenshot mid-run there.
//   node page.mjs DIR
import http from 'node:http';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import puppeteer from 'puppeteer-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const dir = process.argv[2];
const types = { '.js': 'text/javascript', '.html': 'text/html', '.glb': 'model/gltf-binary', '.wav': 'audio/wav' };
const server = http.createServer(async (req, res) => {
  try {
    let url = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    if (url === '/') url = '/index.html';
    const file = url.startsWith('/three/')
      ? path.join(here, 'node_modules', url.slice(1))
      : path.join(dir, path.normalize(url).replace(/^([/\\])+/, ''));
    const body = await readFile(file);
    res.writeHead(200, { 'content-type': types[path.extname(file)] ?? 'application/octet-stream' });
    res.end(body);
  } catch {
    res.writeHead(404);
    res.end();
  }
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM ?? '/usr/lib/chromium/chromium',
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--autoplay-policy=no-user-gesture-required',
    '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
});
try {
  const tab = await browser.newPage();
  await tab.setViewport({ width: 640, height: 520 });
  const errors = [];
  tab.on('pageerror', (e) => errors.push(String(e)));
  tab.on('requestfailed', (r) => errors.push(`${r.url()}: ${r.failure()?.errorText}`));
  tab.on('response', (r) => { if (r.status() >= 400 && !r.url().endsWith('favicon.ico')) errors.push(`${r.url()}: ${r.status()}`); });
  await tab.goto(`http://127.0.0.1:${server.address().port}/`);
  await tab.waitForFunction('window.facefactor && window.facefactor.ready', { timeout: 30000 });
  await tab.click('#play');
  const duration = await tab.evaluate(() => window.facefactor.duration);
  if (process.env.OUT_DIR) {
    await new Promise((ok) => setTimeout(ok, 1000 * Math.min(duration / 2, 2) + 150));
    await tab.screenshot({ path: path.join(process.env.OUT_DIR, 'page.png') });
  }
  await tab.waitForFunction('window.facefactor.runs.length && window.facefactor.runs[0].done', { timeout: 1000 * (duration + 30) });
  const result = await tab.evaluate(() => ({ duration: window.facefactor.duration, run: window.facefactor.runs[0], status: document.getElementById('status').textContent }));
  console.log(JSON.stringify({ ...result, errors }));
} finally {
  await browser.close();
  server.close();
}
