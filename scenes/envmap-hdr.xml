<scene version="3.0.0">
    <!-- The Radiance HDR (RGBE) envmap reader and the envmap's orientation: spheres under
         lights-textures/env.hdr (unrotated), seen against it. -->
    <integrator type="path"/>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world">
            <lookat origin="0, 1, -6" target="0, 0.3, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="192"/>
            <integer name="height" value="128"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>
    <emitter type="envmap">
        <string name="filename" value="lights-textures/env.hdr"/>
    </emitter>
    <shape type="sphere">
        <point name="center" x="-1.2" y="0" z="0"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.2" y="0" z="0"/>
        <bsdf type="conductor"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
            <translate y="-1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.4"/></bsdf>
    </shape>
</scene>
