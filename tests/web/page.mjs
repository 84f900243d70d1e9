// Opens the page `facefactor export --html DIR` wrote in headless Chromium (three.js served from
// this folder's node_modules at /three/), presses play and waits for the run to end. Prints one
// JSON line: the page's duration and its run (the onset on the audio clock, per frame the audio
// clock and the animation time shown). With OUT_DIR set, saves a screenshot mid-run there.
//   node page.mjs DIR
import path from 'node:path';
import { launchChromium, serve } from './browser.mjs';

const dir = process.argv[2];
const server = await serve((url) => path.join(dir, path.normalize(url === '/' ? '/index.html' : url).replace(/^([/\\])+/, '')));
const browser = await launchChromium(['--autoplay-policy=no-user-gesture-required']);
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
