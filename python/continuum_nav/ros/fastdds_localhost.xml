<?xml version="1.0" encoding="UTF-8" ?>
<!-- continuum-nav: DDS on this machine only (shared memory + UDPv4 on 127.0.0.1; Fast DDS's
     built-in transports, which bind every interface, are off). The nodes set
     ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT with it, since rmw_fastrtps's LOCALHOST range
     adds a UDP transport of its own on every interface. The nodes' network option (docs/ros.md)
     or CONTINUUM_NAV_DDS=network skips this file. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>continuum_nav_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>continuum_nav_udp_localhost</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- as ROS's LOCALHOST range: up to 32 participants per domain found on 127.0.0.1 -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="continuum_nav_localhost" is_default_profile="true">
      <rtps>
        <builtin>
          <!-- discovery on loopback, unicast only: a unicast locator given here stops Fast DDS
               from adding its default multicast locator (239.255.0.1) -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>continuum_nav_shm</transport_id>
          <transport_id>continuum_nav_udp_localhost</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
