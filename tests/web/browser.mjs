// What the browser checks share: a local HTTP server (modules do not load from file://) with npm's
// three.js at /three/, and headless Chromium with software WebGL (SwiftShader).
import http from 'node:http';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import puppeteer from 'puppeteer-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const types = { '.js': 'text/javascript', '.html': 'text/html', '.glb': 'model/gltf-binary', '.wav': 'audio/wav' };

// Serves /three/… from node_modules and every other path through `file(url)`, which returns the
// path of the file to send or a string (an HTML page). Resolves to the server, listening.
export async function serve(file) {
  const server = http.createServer(async (req, res) => {
    try {
      const url = decodeURIComponent(new URL(req.url, 'http://x').pathname);
      if (url === '/favicon.ico') {
        res.writeHead(204);
        res.end();
        return;
      }
      const source = url.startsWith('/three/') ? path.join(here, 'node_modules', url.slice(1)) : file(url);
      const isPage = typeof source === 'object' && source.page !== undefined;
      const body = isPage ? source.page : await readFile(source);
      const type = isPage ? 'text/html' : types[path.extname(source)] ?? 'application/octet-stream';
      res.writeHead(200, { 'content-type': type });
      res.end(body);
    } catch {
      res.writeHead(404);
      res.end();
    }
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  return server;
}

// Headless Chromium (Debian's, or $CHROMIUM) kept off the network, with `extra` flags.
export function launchChromium(extra = []) {
  return puppeteer.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/lib/chromium/chromium',
    headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic', ...extra],
  });
}
