#!/usr/bin/env node
// aibo-dash in a real browser. Starts real aibo-sim, aibod (with a token file),
// rcode-bridge and aibo-dash processes on free loopback ports, opens the page
// in headless Chromium (playwright-core), and checks that it shows live values
// that change, that a mode button without the operator token is refused and
// with it switches aibod's mode (checked over the dashboard's API), that ten
// tabs stay live at once, and saves a screenshot (dashboard.png) in --out.
// Every process is stopped by its pid. Exits non-zero, saying why, on failure.
'use strict';

const { spawn } = require('child_process');
const crypto = require('crypto');
const fs = require('fs');
const os = require('os');
const path = require('path');
const readline = require('readline');
const { createRequire } = require('module');

function parseArgs(argv) {
  const want = ['modules', 'chromium', 'aibod', 'sim', 'bridge', 'dash', 'aiboctl', 'actions', 'config', 'out'];
  const a = {};
  for (let i = 0; i < argv.length; i += 2) {
    const k = argv[i].replace(/^--/, '');
    if (!want.includes(k) || i + 1 >= argv.length) fail(`unknown or incomplete argument '${argv[i]}'; takes --${want.join(' --')}`);
    a[k] = argv[i + 1];
  }
  for (const k of want) if (!a[k]) fail(`--${k} is required`);
  return a;
}

function fail(message) {
  console.error(`dash_browser_test: FAIL: ${message}`);
  process.exit(1);
}

const args = parseArgs(process.argv.slice(2));
if (!fs.existsSync(args.chromium)) {
  fail(`no Chromium at ${args.chromium}: install Debian's chromium (sudo apt-get install chromium, ` +
    'or sudo bash deploy/install-deps.sh)');
}
let chromium;
try {
  chromium = createRequire(path.join(args.modules, '..', 'package.json'))('playwright-core').chromium;
} catch (e) {
  fail(`cannot load playwright-core from ${args.modules} (${e.message}); ` +
    'the DashBrowserNpmCi test installs it there with npm ci (needs npm: sudo bash deploy/install-deps.sh)');
}
for (const k of ['aibod', 'sim', 'bridge', 'dash', 'aiboctl']) {
  if (!fs.existsSync(args[k])) fail(`--${k} ${args[k]} does not exist; build it first (cmake --build BUILD --target dash_test)`);
}

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'aibo-dash-browser-'));
fs.mkdirSync(args.out, { recursive: true });
const children = [];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const log = (m) => console.log(`[${new Date().toISOString().slice(11, 23)}] ${m}`);

// A child process whose stderr goes to a log file in the temporary directory.
function start(name, bin, argv) {
  const errPath = path.join(tmp, `${name}.log`);
  const child = spawn(bin, argv, { stdio: ['ignore', 'pipe', fs.openSync(errPath, 'w')] });
  child.name = name;
  child.errPath = errPath;
  child.exited = new Promise((resolve) => child.on('exit', (code, signal) => resolve({ code, signal })));
  child.lines = readline.createInterface({ input: child.stdout });
  child.lineQueue = [];
  child.lines.on('line', (l) => child.lineQueue.push(l));
  children.push(child);
  log(`started ${name} (pid ${child.pid})`);
  return child;
}

async function until(what, fn, timeoutMs = 20000, stepMs = 50) {
  const deadline = Date.now() + timeoutMs;
  let last;
  while (Date.now() < deadline) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      last = e;
    }
    await sleep(stepMs);
  }
  throw new Error(`timed out waiting for ${what}` + (last instanceof Error ? ` (${last.message})` : ''));
}

async function nextLine(child, what) {
  return until(`${child.name} to print ${what}`, () => child.lineQueue.shift());
}

function readPort(file) {
  try {
    const p = parseInt(fs.readFileSync(file, 'utf8'), 10);
    return p > 0 ? p : 0;
  } catch (e) {
    return 0;
  }
}

async function stopAll() {
  for (const c of children.slice().reverse()) {
    if (c.exitCode === null && c.signalCode === null) {
      process.kill(c.pid, 'SIGTERM');
      const r = await Promise.race([c.exited, sleep(10000).then(() => null)]);
      if (!r) {
        process.kill(c.pid, 'SIGKILL');
        await c.exited;
      }
    }
  }
}

async function snapshot(base) {
  const r = await fetch(`${base}/api/snapshot`);
  if (!r.ok) throw new Error(`/api/snapshot: HTTP ${r.status}`);
  return r.json();
}

async function main() {
  const secret = () => crypto.randomBytes(16).toString('hex');
  const tokens = { operator: secret(), viewer: secret(), robot: secret() };
  const write = (name, text) => {
    const p = path.join(tmp, name);
    fs.writeFileSync(p, text, { mode: 0o600 });
    return p;
  };
  const aibodTokens = write('aibod.tokens', Object.entries(tokens).map(([r, t]) => `${r} ${t}`).join('\n') + '\n');
  const robotToken = write('robot.token', `${tokens.robot}\n`);
  const viewerToken = write('viewer.token', `${tokens.viewer}\n`);
  const operatorToken = write('operator.token', `${tokens.operator}\n`);

  // The simulator: fast, with a person who pats the robot's head now and then
  // (praise) and presses its back once (scolding), so rewards, reward entries
  // and finished episodes show up.
  const simArgs = ['--port', '0', '--control-listen', '127.0.0.1:0', '--speed', '4', '--seed', '7'];
  for (const t of [8, 16, 24, 40, 48, 64, 72, 80]) simArgs.push('--pat-at', String(t));
  for (const t of [32, 56]) simArgs.push('--back-at', String(t));
  const sim = start('aibo-sim', args.sim, simArgs);
  const robotAddr = (await nextLine(sim, 'its R-CODE address')).split(' ').pop();
  const simControl = (await nextLine(sim, 'its control address')).split(' ').pop();

  const aibodPortFile = path.join(tmp, 'aibod.port');
  start('aibod', args.aibod, ['--config', args.config, '--state-dir', path.join(tmp, 'state'),
    '--listen', '127.0.0.1:0', '--port-file', aibodPortFile, '--metrics-listen', 'off',
    '--token-file', aibodTokens, '--log-level', 'warn']);
  const aibodPort = await until('aibod to write its port', () => readPort(aibodPortFile));
  const aibodAddr = `127.0.0.1:${aibodPort}`;
  start('rcode-bridge', args.bridge, ['--robot', robotAddr, '--aibod', aibodAddr,
    '--token-file', robotToken, '--actions', args.actions, '--frame-rate', '10']);
  const dashPortFile = path.join(tmp, 'dash.port');
  start('aibo-dash', args.dash, ['--listen', '127.0.0.1:0', '--port-file', dashPortFile,
    '--addr', aibodAddr, '--token-file', viewerToken, '--sim', simControl]);
  const dashPort = await until('aibo-dash to write its port', () => readPort(dashPortFile));
  const base = `http://127.0.0.1:${dashPort}`;
  log(`dashboard at ${base}, aibod ${aibodAddr}, sim ${robotAddr} / ${simControl}`);

  const browser = await chromium.launch({ executablePath: args.chromium, headless: true });
  try {
    const context = await browser.newContext({ viewport: { width: 1400, height: 1000 } });
    const page = await context.newPage();
    const pageErrors = [];
    page.on('pageerror', (e) => pageErrors.push(e.message));
    await page.goto(base + '/');
    if ((await page.title()) !== 'aibo-dash') throw new Error(`page title is '${await page.title()}'`);
    await page.waitForSelector('#link[data-connected="true"]', { timeout: 20000 });
    await page.waitForSelector('#robot[data-linked="true"]', { timeout: 20000 });
    await page.waitForSelector('#page-link[data-connected="true"]');
    await until('the mode to show', async () => (await page.textContent('#mode')) === 'idle');
    log('page loaded: aibod and the robot are linked, mode idle');

    // A mode button without the operator token is refused, and says why.
    await page.click('.mode-btn[data-mode="online"]');
    await until('the refusal', async () => /UNAUTHENTICATED/.test(await page.textContent('#mode-msg')));
    if ((await snapshot(base)).status.mode !== 'idle') throw new Error('mode changed without a token');
    log(`without a token: "${await page.textContent('#mode-msg')}"`);

    // With it, the mode switches: on the page and over the API.
    await page.fill('#token', tokens.operator);
    await page.click('.mode-btn[data-mode="online"]');
    await until('the mode to be online on the page', async () => (await page.textContent('#mode')) === 'online');
    await until('the API to report online', async () => (await snapshot(base)).status.mode === 'online');
    if (!(await page.$('.mode-btn.current[data-mode="online"]'))) throw new Error('online button not marked current');
    log(`mode online: "${await page.textContent('#mode-msg')}"`);

    // Live values that change: the robot's own actions, the yard, the sensors.
    const seen = new Set();
    const yards = new Set();
    await until('three different actions chosen by the policy', async () => {
      seen.add(await page.textContent('#action-seq'));
      yards.add(await page.textContent('#yard-text'));
      return seen.size >= 4 && /policy/.test(await page.textContent('#action-source'));
    }, 30000, 100);
    await until('the robot to move in the yard', async () => {
      yards.add(await page.textContent('#yard-text'));
      return yards.size >= 3;
    }, 30000, 100);
    const bars = await page.evaluate(() => document.querySelector('#qchart').height);
    if (!(bars > 100)) throw new Error(`the Q-value chart is ${bars}px tall: no actions drawn`);
    const sensors = await page.$$eval('#sensors tr', (rows) => rows.map((r) => r.dataset.sensor));
    if (!sensors.includes('Distance')) throw new Error(`no Distance sensor on the page: ${sensors}`);
    log(`live: commands ${[...seen].join(', ')}; sensors ${sensors.length}`);

    // Praise and scolding from the simulated person: rewards, entries, episodes.
    await until('a positive final reward entry', async () => Number(await page.textContent('#count-pos')) > 0, 60000, 200);
    await until('a finished episode on the learning curve', async () =>
      /succeeded/.test(await page.textContent('#curve-text')), 60000, 200);
    await until('a reward in the list', async () => (await page.$$('#rewards li')).length > 0, 30000, 200);
    await until("the person's consistency", async () =>
      /consistency 0\.\d\d \(\d+ of \d+ repeated/.test(await page.textContent('#person')));
    log(`reward entries ${await page.textContent('#count-rc')} / ${await page.textContent('#count-pos')} / ${await page.textContent('#count-neg')}; ${await page.textContent('#curve-text')}`);

    // Ten tabs at once, all live; a mode switched in one shows in all.
    const tabs = [page];
    for (let i = 1; i < 10; i++) {
      const tab = await context.newPage();
      tab.on('pageerror', (e) => pageErrors.push(e.message));
      await tab.goto(base + '/');
      tabs.push(tab);
    }
    for (const [i, tab] of tabs.entries()) {
      await tab.waitForSelector('#page-link[data-connected="true"]', { timeout: 20000 });
      const before = Number(await tab.textContent('#messages'));
      await until(`tab ${i + 1} to keep receiving`, async () => Number(await tab.textContent('#messages')) > before + 5, 20000, 100);
    }
    const last = tabs[9];
    await last.fill('#token', tokens.operator);
    await last.click('.mode-btn[data-mode="combined"]');
    for (const [i, tab] of tabs.entries()) {
      await until(`tab ${i + 1} to show combined`, async () => (await tab.textContent('#mode')) === 'combined');
    }
    if ((await snapshot(base)).status.mode !== 'combined') throw new Error('the API does not report combined');
    log('ten tabs live; a mode switched in the tenth shows in all ten');
    for (const tab of tabs.slice(1)) await tab.close();

    // Dreaming (offline mode) shows its progress as aiboctl runs it.
    await page.click('.mode-btn[data-mode="offline"]');
    await until('offline', async () => (await page.textContent('#mode')) === 'offline');
    const ctl = start('aiboctl', args.aiboctl, ['--addr', aibodAddr, '--token-file', operatorToken,
      'dream', 'start', '--sweeps', '20']);
    const ctlExit = await ctl.exited;
    if (ctlExit.code !== 0) throw new Error(`aiboctl dream start exited with ${ctlExit.code ?? ctlExit.signal}`);
    await until('the dream to show as installed', async () => /installed/.test(await page.textContent('#dream-text')));
    const width = await page.$eval('#dream-bar', (e) => e.style.width);
    if (width !== '100%') throw new Error(`dream bar at ${width} after the dream finished`);
    log(`dreaming: ${await page.textContent('#dream-text')}`);

    await page.click('.mode-btn[data-mode="online"]');
    await until('online again', async () => (await page.textContent('#mode')) === 'online');
    await page.fill('#token', '');
    await until('the policy chart for the robot\'s state', async () =>
      (await page.textContent('#policy-note')) === '' &&
      (await page.evaluate(() => document.querySelector('#qchart').height)) > 100, 20000, 100);
    await sleep(1000);
    const shot = path.join(args.out, 'dashboard.png');
    await page.screenshot({ path: shot, fullPage: true });
    fs.writeFileSync(path.join(args.out, 'snapshot.json'), JSON.stringify(await snapshot(base), null, 2));
    log(`screenshot saved: ${shot}`);
    if (pageErrors.length) throw new Error(`errors in the page: ${pageErrors.join('; ')}`);
  } catch (e) {
    try {
      const pages = browser.contexts().flatMap((c) => c.pages());
      if (pages.length) await pages[0].screenshot({ path: path.join(args.out, 'failure.png'), fullPage: true });
    } catch (ignored) { /* the failure itself is what matters */ }
    throw e;
  } finally {
    await browser.close();
  }
}

main().then(async () => {
  const dash = children.find((c) => c.name === 'aibo-dash');
  await stopAll();
  const r = await dash.exited;
  if (r.code !== 0) fail(`aibo-dash exited with ${r.code ?? r.signal} on SIGTERM`);
  fs.rmSync(tmp, { recursive: true, force: true });
  log('PASS');
}).catch(async (e) => {
  await stopAll();
  for (const c of children) {
    const text = fs.existsSync(c.errPath) ? fs.readFileSync(c.errPath, 'utf8').split('\n').slice(-15).join('\n') : '';
    console.error(`--- ${c.name} (last lines) ---\n${text}`);
  }
  fs.rmSync(tmp, { recursive: true, force: true });
  fail(e.stack || String(e));
});
