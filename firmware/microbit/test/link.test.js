// Relay and cars together over a lossy radio: heartbeats, repeated stops, the band.
'use strict';
const { test } = require('node:test');
const assert = require('node:assert/strict');
const { frame } = require('./shim');
const { lab, wheels, commands, frames, replies } = require('./lab');

test('heartbeats reach the host: id, last command seq, serial number, version, about 5 per second per car', () => {
  const { ether, relay, cars } = lab(2);
  relay.hostWrite(frame(41, 'M,0,30,30') + frame(42, 'M,1,0,0'));
  ether.run(2000);
  const beats = frames(relay).filter((r) => r.type === 'H');
  for (const k of [0, 1]) {
    const mine = beats.filter((b) => b.args[0] === k);
    assert.ok(mine.length >= 8 && mine.length <= 11, `car ${k}: ${mine.length} heartbeats in 2 s`);
    const [robot, applied, battery, serial, version, echo] = mine.at(-1).args;
    assert.deepEqual([robot, applied, battery], [k, 41 + k, 0], 'robot, last seq applied, battery not measured');
    assert.equal(String(serial).padStart(8, '0'), cars[k].serial.toString(16).toUpperCase().padStart(8, '0'), 'its serial number, hex');
    assert.deepEqual([version, echo], [2, 0], 'firmware version; no marker colours yet');
  }
  const seqs = beats.map((b) => b.seq);
  assert.equal(new Set(seqs).size, seqs.length, 'the relay numbers them');
});

test('stop all is sent three times: a car still stops when two of them are lost', () => {
  const { ether, relay, cars } = lab(2);
  relay.hostWrite(frame(1, 'M,0,100,100') + frame(2, 'M,1,-100,100'));
  ether.run(30);
  assert.deepEqual(wheels(cars[1]), [-100, 100]);
  let stopsLost = 0;
  ether.loss = (from, to, bytes) => from === relay && bytes[1] === 2 && stopsLost++ < 4; // 2 per car
  relay.hostWrite(frame(3, 'S'));
  ether.run(40);
  assert.equal(commands(relay).filter((p) => p.bytes[1] === 2).length, 3);
  for (const c of cars) assert.deepEqual(wheels(c), [0, 0]);
  assert.ok(ether.now < 100 + 250, 'stopped by the packet, not the watchdog');
  // And a command after the stop is not undone by a late repeat.
  relay.hostWrite(frame(4, 'M,0,50,50'));
  ether.run(40);
  assert.deepEqual(wheels(cars[0]), [50, 50]);
});

test('with 30% radio loss, refreshed commands keep a car driving and every frame is answered', () => {
  // Ten labs, each its own loss pattern: the watchdog stops a car only after two
  // refreshes in a row are lost (p = 0.09 a check), and the next one drives it again.
  let stopped = 0;
  for (let seed = 1; seed <= 10; seed++) {
    const { ether, relay, cars } = lab(1, seed);
    ether.randomLoss(0.3);
    let seq = 1;
    for (let i = 0; i < 30; i++) {
      relay.hostWrite(frame(seq++, 'M,0,120,120'));
      ether.run(100);
      if (wheels(cars[0])[0] === 0) stopped++;
    }
    assert.ok(cars[0].radioLost > 3, 'packets were lost');
    assert.deepEqual(wheels(cars[0]), [120, 120]);
    assert.equal(replies(relay).filter((r) => r.type === 'A').length, 30, 'the serial link is not the radio');
  }
  assert.ok(stopped <= 45, `stopped at ${stopped} of 300 checks`);
});

test('the host moves the band: cars follow, and one that missed it falls back and is fetched', () => {
  const { ether, relay, cars } = lab(2);
  // Car 1 misses every band change packet.
  ether.loss = (from, to, bytes) => to === cars[1] && bytes[1] === 5;
  relay.hostWrite(frame(1, 'F,25'));
  ether.run(30);
  assert.equal(relay.band, 25);
  assert.equal(cars[0].band, 25);
  assert.equal(cars[1].band, 76, 'missed it');
  relay.hostWrite(frame(2, 'P'));
  ether.run(10);
  assert.deepEqual(replies(relay).map((r) => [r.type, r.args.slice(1)]), [['A', []], ['R', [42, 25]]]);
  ether.loss = () => false;
  // Silent for 3 s on a band other than the default? It is already on the default band,
  // where the relay also beacons once a second.
  ether.run(1100);
  assert.equal(cars[1].band, 25, 'fetched by the beacon on the default band');
  relay.hostWrite(frame(3, 'M,1,70,70'));
  ether.run(30);
  assert.deepEqual(wheels(cars[1]), [70, 70]);
});

test('a car whose relay went away returns to the default band', () => {
  const { ether, relay, cars } = lab(1);
  relay.hostWrite(frame(1, 'F,40'));
  ether.run(30);
  assert.equal(cars[0].band, 40);
  ether.devices.splice(ether.devices.indexOf(relay), 1); // unplugged
  ether.run(3100);
  assert.equal(cars[0].band, 76);
});
