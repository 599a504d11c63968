// Loads a page written by `atlasgs view` in headless Chromium (WebGL through its software renderer),
// waits for the page's own ready signal, takes a screenshot per layer and checks that each is not
// blank and that what it shows covers a sensible part of the canvas.
//
// usage: node browser_test.mjs <viewer dir> <screenshot dir> [--min-cover F] [--max-cover F]
// Prints one JSON line per screenshot; exits non-zero on the first failed check.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';
import { PNG } from 'pngjs';

const args = process.argv.slice(2);
if (args.length < 2) {
  console.error('usage: node browser_test.mjs <viewer dir> <screenshot dir> [--min-cover F] [--max-cover F]');
  process.exit(2);
}
const [viewerDir, shotDir] = args;
const option = (name, fallback) => {
  const i = args.indexOf(name);
  return i >= 0 ? Number(args[i + 1]) : fallback;
};
const minCover = option('--min-cover', 0.05);
const maxCover = option('--max-cover', 0.95);
const executablePath = process.env.ATLASGS_CHROMIUM || '/usr/bin/chromium';
const page_url = pathToFileURL(path.resolve(viewerDir, 'index.html')).href;
fs.mkdirSync(shotDir, { recursive: true });

// Fraction of pixels that differ from the background colour (read off the page's corner, outside
// the panel), and the bounding box of those pixels as fractions of the image.
function coverage(png) {
  const { width, height, data } = png;
  const at = (x, y) => 4 * (y * width + x);
  const b = at(width - 2, 2);
  const bg = [data[b], data[b + 1], data[b + 2]];
  let covered = 0;
  let x0 = width;
  let y0 = height;
  let x1 = -1;
  let y1 = -1;
  for (let y = 0; y < height; ++y) {
    for (let x = 0; x < width; ++x) {
      const i = at(x, y);
      const d = Math.abs(data[i] - bg[0]) + Math.abs(data[i + 1] - bg[1]) + Math.abs(data[i + 2] - bg[2]);
      if (d > 24) {
        ++covered;
        x0 = Math.min(x0, x);
        y0 = Math.min(y0, y);
        x1 = Math.max(x1, x);
        y1 = Math.max(y1, y);
      }
    }
  }
  return {
    cover: covered / (width * height),
    bbox: x1 < 0 ? null : [x0 / width, y0 / height, (x1 + 1) / width, (y1 + 1) / height],
  };
}

const browser = await chromium.launch({
  executablePath,
  headless: true,
  args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--no-sandbox',
         '--disable-dev-shm-usage'],  // containers often give /dev/shm only 64 MB
});
let failed = false;
try {
  const page = await browser.newPage({ viewport: { width: 800, height: 600 } });
  const messages = [];
  page.on('console', (m) => messages.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => messages.push(`pageerror: ${e.message}`));
  const t0 = Date.now();
  await page.goto(page_url);
  await page.waitForFunction(() => window.atlasgsViewer && (window.atlasgsViewer.ready || window.atlasgsViewer.error), null, {
    timeout: 120000,
  });
  const loadSeconds = (Date.now() - t0) / 1000;
  const error = await page.evaluate(() => window.atlasgsViewer.error);
  if (error) throw new Error(`the page reported: ${error}\n${messages.join('\n')}`);

  // Every layer the data has, switched through the page's own controls.
  const layers = await page.evaluate(() =>
    ['mesh', 'splats'].filter((v) => !document.getElementById('layer-' + v).disabled),
  );
  if (layers.length === 0) throw new Error('the page has neither a mesh nor splats');
  // Screenshots of the canvas alone: the panel and the status line are hidden for them.
  const shoot = async (name, extra) => {
    await page.evaluate(() => new Promise((r) => setTimeout(r, 1500)));
    const stats = await page.evaluate(() => window.atlasgsViewer.stats);
    await page.evaluate(() => {
      for (const id of ['panel', 'stats']) document.getElementById(id).style.visibility = 'hidden';
    });
    const file = path.join(shotDir, `${name}.png`);
    await page.screenshot({ path: file });
    await page.evaluate(() => {
      for (const id of ['panel', 'stats']) document.getElementById(id).style.visibility = 'visible';
    });
    const c = coverage(PNG.sync.read(fs.readFileSync(file)));
    const ok = c.cover >= minCover && c.cover <= maxCover;
    console.log(JSON.stringify({ shot: name, file, cover: Number(c.cover.toFixed(4)), bbox: c.bbox,
                                 load_s: loadSeconds, stats, ...extra, ok }));
    if (!ok) {
      console.error(`${file}: ${name} covers ${(100 * c.cover).toFixed(1)} % of the canvas, outside ` +
                    `[${100 * minCover}, ${100 * maxCover}] %`);
      failed = true;
    }
  };
  for (const layer of layers) {
    await page.check('#layer-' + layer);
    await shoot(layer, {});
    if (layer === 'mesh' && !(await page.isDisabled('#color-error'))) {
      await page.check('#color-error');
      await shoot('mesh_error', {});
      await page.check('#color-rgb');
    }
  }
  const late = await page.evaluate(() => window.atlasgsViewer.error);
  if (late) throw new Error(`the page reported: ${late}`);
} catch (e) {
  console.error(String(e.stack || e));
  failed = true;
} finally {
  await browser.close();
}
process.exit(failed ? 1 : 0);
