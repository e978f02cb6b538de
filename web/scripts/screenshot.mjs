/**
 * `node scripts/screenshot.mjs URL OUT.png [WIDTHxHEIGHT] [WAIT_MS]`: a screenshot of the demo page
 * in headless Chromium on SwiftShader (for docs), printing the page's console errors and HUD.
 */
import { chromiumPath } from '../test/helpers/browser.mjs';
import { chromium } from 'playwright-core';
const browser = await chromium.launch({ executablePath: chromiumPath(), headless: true, args: ['--use-angle=swiftshader','--enable-unsafe-swiftshader','--ignore-gpu-blocklist','--no-sandbox','--disable-background-networking'] });
const [ width, height ] = ( process.argv[ 4 ] ?? '1000x600' ).split( 'x' ).map( Number );
const page = await browser.newPage({ viewport: { width, height } });
const errs = [];
page.on('pageerror', e => errs.push(String(e))); page.on('console', m => { if (m.type()==='error' || m.type()==='warning') errs.push(m.text()); });
await page.goto(process.argv[2]);
await page.waitForFunction(() => window.mirrorbakeDemo, null, { timeout: 60000 });
await page.waitForTimeout(Number(process.argv[5] ?? 6000));
await page.screenshot({ path: process.argv[3] });
console.log(errs, await page.evaluate(() => document.getElementById('hud').textContent));
await browser.close();
