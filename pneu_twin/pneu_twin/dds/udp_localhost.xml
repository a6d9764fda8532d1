<?xml version="1.0" encoding="UTF-8" ?>
<!-- pneu-twin's Fast DDS profile: discovery on this machine only, every sample over
     UDPv4 (loopback), no shared-memory transport.

     What rmw_fastrtps (Jazzy) does for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, less its
     shared-memory transport: no multicast discovery (one default unicast metatraffic
     locator), 127.0.0.1 as the initial peer, 32 participants' ports probed on it.  The rmw
     applies its own transports for LOCALHOST over any profile, so this one is used with
     ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (the rmw then leaves the transports to
     this file).  Why no shared memory: see README, "DDS transport". -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
    <profiles>
        <transport_descriptors>
            <transport_descriptor>
                <transport_id>pneu_udpv4</transport_id>
                <type>UDPv4</type>
                <maxInitialPeersRange>32</maxInitialPeersRange>
                <!-- loopback only: no socket on another interface, so nothing of the
                     twin's traffic can leave this machine (the rmw's LOCALHOST keeps
                     discovery here but binds its UDP sockets on every interface) -->
                <interfaceWhiteList>
                    <address>127.0.0.1</address>
                </interfaceWhiteList>
            </transport_descriptor>
        </transport_descriptors>
        <participant profile_name="pneu_udp_localhost" is_default_profile="true">
            <rtps>
                <builtin>
                    <metatrafficUnicastLocatorList>
                        <locator>
                            <udpv4/>
                        </locator>
                    </metatrafficUnicastLocatorList>
                    <initialPeersList>
                        <locator>
                            <udpv4>
                                <address>127.0.0.1</address>
                            </udpv4>
                        </locator>
                    </initialPeersList>
                </builtin>
                <userTransports>
                    <transport_id>pneu_udpv4</transport_id>
                </userTransports>
                <useBuiltinTransports>false</useBuiltinTransports>
            </rtps>
        </participant>
    </profiles>
</dds>
