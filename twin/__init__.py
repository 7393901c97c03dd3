"""The MuJoCo digital twin of the follower car and the leader truck.

Importing ``twin`` does nothing; programs that render call ``twin.gl.choose_backend()``
before anything imports MuJoCo.
"""
