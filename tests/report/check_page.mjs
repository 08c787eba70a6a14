// Loads a `tpsc report` page in headless Chromium through the DevTools protocol (over
// --remote-debugging-pipe: no npm package, no port) and checks what a reader would see:
//   node check_page.mjs PAGE.html [--screenshot OUT.png] [--expect-3d | --expect-no-3d]
//                       [--expect-note TEXT] [--expect-plots N]
// Fails (exit 1, one line per problem) on any console error or uncaught exception, a blank
// screenshot, or, with --expect-3d, a 3-D view that does not change when the frame slider is
// clicked. Exit 77 (ctest's skip) when no Chromium is installed.
import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';

const args = process.argv.slice(2);
const page = args[0];
const opt = (name) => { const i = args.indexOf(name); return i < 0 ? null : args[i + 1]; };
const flag = (name) => args.includes(name);
if (!page || !fs.existsSync(page)) { console.error(`check_page: no page ${page}`); process.exit(2); }

function findChromium() {
  const names = [process.env.CHROMIUM, 'chromium', 'chromium-browser', 'google-chrome'].filter(Boolean);
  for (const n of names) {
    try { return execFileSync('sh', ['-c', `command -v "${n}"`]).toString().trim(); } catch { /* next */ }
  }
  return null;
}
const chromium = findChromium();
if (!chromium) {
  console.log('SKIP: no chromium (apt install chromium; scripts/tpsc-setup.sh test installs it)');
  process.exit(77);
}

const problems = [];
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'tpsc-report-chromium-'));
const flags = ['--headless', '--remote-debugging-pipe', `--user-data-dir=${profile}`, '--no-first-run',
  '--no-default-browser-check', '--disable-extensions', '--disable-background-networking',
  // WebGL without a GPU: SwiftShader, which Chromium only uses when asked to.
  '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--window-size=1280,1800', '--hide-scrollbars'];
if (process.getuid && process.getuid() === 0) flags.push('--no-sandbox');  // root in CI containers
const proc = spawn(chromium, [...flags, 'about:blank'], { stdio: ['ignore', 'ignore', 'pipe', 'pipe', 'pipe'] });
let stderr = '';
proc.stderr.on('data', (d) => { stderr += d; });
const toChrome = proc.stdio[3], fromChrome = proc.stdio[4];

let nextId = 1, buf = Buffer.alloc(0);
const pending = new Map(), listeners = [];
fromChrome.on('data', (chunk) => {
  buf = Buffer.concat([buf, chunk]);
  let end;
  while ((end = buf.indexOf(0)) >= 0) {
    const msg = JSON.parse(buf.subarray(0, end).toString());
    buf = buf.subarray(end + 1);
    if (msg.id && pending.has(msg.id)) {
      const { resolve, reject } = pending.get(msg.id);
      pending.delete(msg.id);
      if (msg.error) reject(new Error(`${msg.error.message}`)); else resolve(msg.result);
    } else if (msg.method) {
      for (const l of listeners) l(msg);
    }
  }
});
function send(method, params = {}, sessionId) {
  const id = nextId++;
  toChrome.write(JSON.stringify({ id, method, params, sessionId }) + '\0');
  return new Promise((resolve, reject) => pending.set(id, { resolve, reject }));
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// A PNG screenshot (8-bit RGB or RGBA) as pixels.
function decodePng(png) {
  let off = 8, w = 0, h = 0, type = 0;
  const idat = [];
  while (off < png.length) {
    const len = png.readUInt32BE(off), name = png.toString('ascii', off + 4, off + 8);
    const body = png.subarray(off + 8, off + 8 + len);
    if (name === 'IHDR') {
      w = body.readUInt32BE(0); h = body.readUInt32BE(4); type = body[9];
      if (body[8] !== 8 || (type !== 2 && type !== 6)) throw new Error('unexpected PNG format');
    } else if (name === 'IDAT') idat.push(body);
    off += 12 + len;
  }
  const bpp = type === 6 ? 4 : 3, stride = w * bpp;
  const raw = zlib.inflateSync(Buffer.concat(idat)), px = Buffer.alloc(h * stride);
  for (let y = 0; y < h; ++y) {
    const f = raw[y * (stride + 1)], src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; ++x) {
      const a = x >= bpp ? px[y * stride + x - bpp] : 0, b = y ? px[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y ? px[(y - 1) * stride + x - bpp] : 0;
      let v = src[x];
      if (f === 1) v += a; else if (f === 2) v += b; else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) { const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      px[y * stride + x] = v & 255;
    }
  }
  return { w, h, bpp, px };
}

async function main() {
  const { targetId } = await send('Target.createTarget', { url: 'about:blank' });
  const { sessionId } = await send('Target.attachToTarget', { targetId, flatten: true });
  const s = (m, p) => send(m, p, sessionId);
  listeners.push((msg) => {
    if (msg.sessionId !== sessionId) return;
    if (msg.method === 'Runtime.consoleAPICalled' && (msg.params.type === 'error' || msg.params.type === 'assert'))
      problems.push('console error: ' + msg.params.args.map((a) => a.value ?? a.description ?? '').join(' '));
    if (msg.method === 'Runtime.exceptionThrown')
      problems.push('uncaught: ' + (msg.params.exceptionDetails.exception?.description ?? msg.params.exceptionDetails.text));
    if (msg.method === 'Log.entryAdded' && msg.params.entry.level === 'error')
      problems.push('browser error: ' + msg.params.entry.text + (msg.params.entry.url ? ' (' + msg.params.entry.url + ')' : ''));
  });
  await s('Runtime.enable');
  await s('Log.enable');
  await s('Page.enable');
  await s('Emulation.setDeviceMetricsOverride', { width: 1280, height: 1800, deviceScaleFactor: 1, mobile: false });
  const evaluate = async (expr) => {
    const r = await s('Runtime.evaluate', { expression: expr, returnByValue: true, awaitPromise: true });
    if (r.exceptionDetails) throw new Error('evaluate: ' + (r.exceptionDetails.exception?.description ?? r.exceptionDetails.text));
    return r.result.value;
  };
  await s('Page.navigate', { url: 'file://' + path.resolve(page) });
  const t0 = Date.now();
  while ((await evaluate('document.body && document.body.dataset.ready || ""')) !== '1') {
    if (Date.now() - t0 > 30000) { problems.push('the page did not finish drawing in 30 s'); return; }
    await sleep(100);
  }
  const view = await evaluate('document.body.dataset.view');
  console.log(`page ${page}: ${fs.statSync(page).size} bytes, view ${view}`);

  const shot = Buffer.from((await s('Page.captureScreenshot', { format: 'png' })).data, 'base64');
  if (opt('--screenshot')) fs.writeFileSync(opt('--screenshot'), shot);
  const img = decodePng(shot);
  const colours = new Set();
  let inked = 0;
  for (let i = 0; i < img.w * img.h; ++i) {
    const r = img.px[i * img.bpp], g = img.px[i * img.bpp + 1], b = img.px[i * img.bpp + 2];
    colours.add((r << 16) | (g << 8) | b);
    if (r < 235 || g < 235 || b < 235) ++inked;
  }
  const inkedShare = inked / (img.w * img.h);
  console.log(`screenshot ${img.w}x${img.h}: ${colours.size} colours, ${(100 * inkedShare).toFixed(1)} % not white`);
  if (colours.size < 16 || inkedShare < 0.03) problems.push('the screenshot is blank');

  const plots = await evaluate('document.querySelectorAll("svg.plot").length');
  if (opt('--expect-plots') && plots < +opt('--expect-plots'))
    problems.push(`${plots} plots, expected at least ${opt('--expect-plots')}`);
  const note = opt('--expect-note');
  if (note) {
    const notes = await evaluate('(document.getElementById("notes") || {}).textContent || ""');
    if (!notes.includes(note)) problems.push(`no note "${note}" on the page (notes: "${notes}")`);
  }
  if (flag('--expect-no-3d') && view !== 'none') problems.push(`a 3-D view (${view}), expected none`);
  if (flag('--expect-3d')) {
    if (view !== '3d') { problems.push(`no 3-D view (${view})`); return; }
    // What the canvas shows: a hash of its pixels and how many differ from the background.
    const canvasState = `(() => {
      const v = document.getElementById('view'), c = v.querySelector('canvas');
      const k = document.createElement('canvas'); k.width = c.width; k.height = c.height;
      const g = k.getContext('2d'); g.drawImage(c, 0, 0);
      const d = g.getImageData(0, 0, k.width, k.height).data;
      let h = 2166136261, lit = 0;
      for (let i = 0; i < d.length; i += 4) {
        h = Math.imul(h ^ (d[i] | d[i + 1] << 8 | d[i + 2] << 16), 16777619) >>> 0;
        if (Math.abs(d[i] - 0x20) + Math.abs(d[i + 1] - 0x24) + Math.abs(d[i + 2] - 0x2a) > 30) ++lit;
      }
      return { hash: h, lit, frame: +v.dataset.frame, renders: +v.dataset.renders };
    })()`;
    const before = await evaluate(canvasState);
    const frames = await evaluate('+document.getElementById("frame").max + 1');
    // Click the slider at three quarters of its length, as a reader would.
    const r = await evaluate(`(() => { const e = document.getElementById('frame'); e.scrollIntoView({block: 'center'});
      const b = e.getBoundingClientRect(); return { x: b.left, y: b.top + b.height / 2, w: b.width }; })()`);
    const x = r.x + 0.75 * r.w, y = r.y;
    await s('Input.dispatchMouseEvent', { type: 'mouseMoved', x, y });
    await s('Input.dispatchMouseEvent', { type: 'mousePressed', x, y, button: 'left', clickCount: 1 });
    await s('Input.dispatchMouseEvent', { type: 'mouseReleased', x, y, button: 'left', clickCount: 1 });
    await sleep(300);
    const after = await evaluate(canvasState);
    console.log(`3-D view: frame ${before.frame} -> ${after.frame} of ${frames}, ${before.lit} -> ${after.lit} lit pixels, ` +
      `renders ${before.renders} -> ${after.renders}`);
    if (before.lit < 500) problems.push(`the 3-D view is nearly empty (${before.lit} lit pixels)`);
    if (!(after.frame > before.frame) || Math.abs(after.frame - 0.75 * (frames - 1)) > Math.max(3, 0.05 * frames))
      problems.push(`the slider click moved to frame ${after.frame}, expected about ${Math.round(0.75 * (frames - 1))}`);
    if (after.hash === before.hash) problems.push('the 3-D view did not change when the frame changed');
  }
}

const timer = setTimeout(() => { problems.push('timed out after 90 s'); finish(); }, 90000);
let finished = false, exited = false;
async function finish() {
  if (finished) return;
  finished = true;
  clearTimeout(timer);
  // Browser.close lets Chromium's helpers end before its profile is removed.
  if (!exited) {
    send('Browser.close').catch(() => {});
    for (let i = 0; i < 50 && !exited; ++i) await sleep(100);
    if (!exited) proc.kill('SIGKILL');
  }
  try { fs.rmSync(profile, { recursive: true, force: true, maxRetries: 5, retryDelay: 200 }); } catch { /* a stray temp dir */ }
  for (const p of problems) console.log('FAIL: ' + p);
  if (!problems.length) console.log('ok');
  process.exit(problems.length ? 1 : 0);
}
proc.on('exit', (code) => {
  exited = true;
  if (!finished) { problems.push(`chromium exited (${code}): ${stderr.split('\n').filter((l) => l).slice(-2).join(' | ')}`); finish(); }
});
main().catch((e) => problems.push('driver: ' + e.message)).finally(finish);
