"""The soak benchmark's resource readings see what a leak would leave behind."""

from benchmarks.soak import resources


def test_an_open_file_and_a_thread_show_in_the_readings(tmp_path):
    import threading

    before = resources()
    handle = open(tmp_path / "held", "w")
    release = threading.Event()
    worker = threading.Thread(target=release.wait)
    worker.start()
    try:
        during = resources()
        assert during.open_files == before.open_files + 1 and during.threads == before.threads + 1
        assert during.rss_mib > 10
    finally:
        release.set()
        worker.join()
        handle.close()
