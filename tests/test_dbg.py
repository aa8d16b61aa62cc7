import subprocess, sys, time, os
from pathlib import Path
from protocol.zenoh_transport import ZenohTransport
def test_x():
    hub = ZenohTransport.open('router', listen=['tcp/127.0.0.1:0'], admin=True)
    ep=[l for l in hub.router_locators() if l.startswith('tcp')][0]
    w=hub.watch('sqkf/zt/alive/robot/*')
    p=subprocess.Popen([sys.executable,'/work/main/tests/procs/fake_robot.py',ep,'zt','1'], env=dict(os.environ, PYTHONPATH='/work/main')); q=subprocess.Popen([sys.executable,'/work/main/tests/procs/fake_robot.py',ep,'zt','2'], env=dict(os.environ, PYTHONPATH='/work/main'))
    ok = w.wait_for(lambda a: len(a)==2, 10)
    print("OK", ok, w.alive(), p.poll(), ep)
    p.terminate(); p.wait(5); hub.close()
    assert ok
